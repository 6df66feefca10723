#!/usr/bin/env bash
# The rclpy suite, inside the loopback-only namespace (tests/e2e/netns.sh runs this): the tests in
# two pytest-xdist workers, then those marked `alone` (a million particles' clouds, which take both
# cores) one after another with nothing beside them. The suite waits on discovery and the nodes'
# timers more than on the CPU: 429 s in one process, 253 s in two workers, here. Each test has a
# ROS domain of its own (conftest.py). Arguments go to both pytest runs.
#   bash tests/e2e/netns.sh bash tests/e2e/suite.sh [PYTEST ARGS...]
set -uo pipefail
cd "$(dirname "$0")/../.."
.venv/bin/python -m pytest -n 2 -m "not alone" "$@" tests/e2e
parallel=$?
.venv/bin/python -m pytest -m alone "$@" tests/e2e
alone=$?
[ "$parallel" = 0 ] && [ "$alone" = 0 ]
