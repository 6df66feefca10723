#!/usr/bin/env bash
# Runs a command in a fresh network namespace with only loopback (multicast routed to lo), so DDS
# discovery never leaves this machine. Needs root (or an unprivileged user namespace).
set -euo pipefail
if [ "${PARTICLE_SIM_IN_NETNS:-}" = 1 ]; then exec "$@"; fi
if [ "$(id -u)" = 0 ]; then pre=(unshare -n); else pre=(unshare -rn); fi
exec "${pre[@]}" env PARTICLE_SIM_IN_NETNS=1 bash -c '
  ip link set lo up && ip link set lo multicast on && ip route add 224.0.0.0/4 dev lo || exit 97
  exec "$@"' _ "$@"
