#!/usr/bin/env bash
# One command: set up a fresh machine and run the main job: the TASK / PRIM / SERVO hierarchy
# as ROS 2 processes over DDS (localhost only) with the default 3-joint configuration,
# recording a bag into bags/ and printing what PRIM learned. Extra options go to `artforms run`
# (e.g. --segments 200).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/artforms run --config config/seed_3joint_chained.yaml --out runs/main "$@"
