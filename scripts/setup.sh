#!/usr/bin/env bash
# Create (or reuse) the project venv and install artforms_ros with the PyPI ROS 2 wheels.
# On a machine with a ROS 2 distribution, use colcon instead (see README) so the
# distribution's own rclpy is used.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
VENV=${ARTFORMS_VENV:-.venv}
if [ ! -x "$VENV/bin/python" ]; then
  "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --upgrade pip 2>&1 | grep -v "is ignored" || true
"$VENV/bin/python" -m pip install --quiet -e ".[ros,test]" 2>&1 | grep -v -e "is ignored" -e "^$" || true
"$VENV/bin/python" -c "import artforms_ros, numba, rclpy" >/dev/null
echo "artforms_ros installed in $VENV"
