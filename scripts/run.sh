#!/usr/bin/env bash
# The qfusion main job: installs what is missing, builds the simulator (host
# preset, only the qfusion-sim target) and runs the simulated scenario through
# the fusion engine:
#
#   scripts/run.sh [qfusion-sim run options...]
#
# Arguments are passed to `qfusion-sim run`; see `scripts/run.sh --help`.
# Build output goes to stderr, so stdout carries only the simulator's output.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."

bash scripts/bootstrap.sh run >&2 || {
  echo "run.sh: scripts/bootstrap.sh could not install the build dependencies" >&2
  exit 1
}

{
  cmake --preset host &&
  cmake --build --preset host --target qfusion-sim
} >&2 || {
  echo "run.sh: building qfusion-sim (preset host) failed" >&2
  exit 1
}

exec build/host/sim/qfusion-sim run "$@"
