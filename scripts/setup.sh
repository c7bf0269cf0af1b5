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
"$VENV/bin/python" -m pip install --quiet -e ".[ros,test,video,compare]" 2>&1 | grep -v -e "is ignored" -e "^$" || true
# numba's cache indexes name the modules of the types they were compiled with: after a module has
# moved (a pull that reorganised the package) an old index fails to load with ModuleNotFoundError
# instead of recompiling. They are kept only while the package's module list is the one they were
# compiled against.
stamp="$VENV/.artforms_module_list"
now=$(find artforms_ros servo_sim task_sim -name '*.py' -not -path '*__pycache__*' | sort | cksum)
if [ "$(cat "$stamp" 2>/dev/null)" != "$now" ]; then
  find artforms_ros servo_sim task_sim -path '*__pycache__*' \( -name '*.nbi' -o -name '*.nbc' \) -delete
  echo "$now" > "$stamp"
fi
"$VENV/bin/python" -c "import artforms_ros, numba, rclpy" >/dev/null
echo "artforms_ros installed in $VENV"
