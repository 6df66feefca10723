#!/usr/bin/env bash
# mean_steps.sh LABEL: the mean steps/s of the node's stats lines ("steps_per_second: X") on
# stdin, or a loud failure (exit 1) when there were none: a node that did not run gives no
# figure, never "-nan".
awk -v what="$1" '{s+=$2; n++} END {if (n == 0) {printf "%s: NO STATS (the node did not run or logged none)\n", what; exit 1} printf "%s: %.0f steps/s (mean of the last %d stats windows)\n", what, s/n, n}'
