#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder's image (Ubuntu): it installs
# mbot-lab from the source copy in this bundle into a virtual environment, $AUTOGRADER_ROOT/venv,
# with a Python >= 3.11 (installed with apt when the image has none).
#
# Environment:
#   AUTOGRADER_ROOT        where Gradescope keeps the autograder (default /autograder)
#   MBOT_LAB_PYTHON        the Python to build the environment from (default: the newest
#                          python3.x >= 3.11 on PATH)
#   MBOT_LAB_SKIP_INSTALL  when 1, only find the Python and say which (for a dry run)
set -euo pipefail

ROOT="${AUTOGRADER_ROOT:-/autograder}"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

new_enough() { "$1" -c 'import sys; sys.exit(sys.version_info < (3, 11))' 2>/dev/null; }

PYTHON="${MBOT_LAB_PYTHON:-}"
if [ -z "$PYTHON" ]; then
  for candidate in python3.13 python3.12 python3.11 python3; do
    if command -v "$candidate" >/dev/null && new_enough "$candidate"; then PYTHON="$candidate"; break; fi
  done
fi
if [ -z "$PYTHON" ] && [ "${MBOT_LAB_SKIP_INSTALL:-0}" != 1 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq python3.11 python3.11-venv >/dev/null
  PYTHON=python3.11
fi
if [ -z "$PYTHON" ] || ! new_enough "$PYTHON"; then
  echo "setup.sh: mbot-lab needs Python 3.11 or newer; ${PYTHON:-none} was found" >&2
  exit 1
fi
echo "setup.sh: $("$PYTHON" --version) at $(command -v "$PYTHON")"
[ "${MBOT_LAB_SKIP_INSTALL:-0}" = 1 ] && exit 0

"$PYTHON" -m venv "$ROOT/venv"
"$ROOT/venv/bin/python" -m pip install --quiet --upgrade pip
# Editable: the grader reads the worlds and the course logs from the source tree.
"$ROOT/venv/bin/python" -m pip install --quiet -e "$HERE/mbot-lab"
"$ROOT/venv/bin/mbot-lab" --version
