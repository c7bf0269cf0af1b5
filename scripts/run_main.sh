#!/usr/bin/env bash
# One command: set up a fresh machine and run the main job with the default configuration.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
exec .venv/bin/artforms experiment --config config/seed_3joint_chained.yaml --out runs/main "$@"
