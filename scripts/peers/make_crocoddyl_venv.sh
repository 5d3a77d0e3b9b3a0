#!/usr/bin/env bash
# Make the virtual environment of the Crocoddyl peer, OUTSIDE the project's environment.
#
# crocoddyl 3.2.1 (the PyPI wheel) corrupts memory beside pin 4.1.0 (MemoryError or a
# segfault once a problem has two ContactModel6D and a wrench-cone cost) and works beside
# pin 4.0.0: the peer gets its own interpreter with pin 4.0.0. occtrl itself is not
# installed there: scripts/peers/crocoddyl_balance.py puts this checkout on sys.path, so the
# peer closes its loop on the same occtrl.sim plant as our controllers (occtrl.sim imports
# numpy, pinocchio and mujoco only).
#
# usage: scripts/peers/make_crocoddyl_venv.sh [DIR]   (default ~/.cache/occtrl/peers/crocoddyl)
# Prints the path of the venv's python on its last line.
set -euo pipefail
DIR="${1:-${OCCTRL_PEERS:-$HOME/.cache/occtrl/peers}/crocoddyl}"
PY="${PYTHON:-python3}"
if [ ! -x "$DIR/bin/python" ]; then
    "$PY" -m venv "$DIR"
fi
# the project's pip constraints (if any) are for the project's environment, not this one
export PIP_CONSTRAINT=""
"$DIR/bin/python" -m pip install --quiet --disable-pip-version-check \
    "pin==4.0.0" "crocoddyl==3.2.1" "mujoco==4.1.0" "numpy"
"$DIR/bin/python" - <<'PY'
import crocoddyl, mujoco, pinocchio
assert pinocchio.__version__ == "4.0.0", pinocchio.__version__
print("crocoddyl", crocoddyl.__version__, "pin", pinocchio.__version__, "mujoco", mujoco.__version__)
PY
echo "$DIR/bin/python"
