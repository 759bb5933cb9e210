#!/usr/bin/env bash
# Create .venv from nothing (PyPI only) and install barrel_ros with the ament layout that
# `ros2 run barrel_ros <exe>` expects under a prefix:
#   <prefix>/share/ament_index/resource_index/packages/barrel_ros   (index marker)
#   <prefix>/share/barrel_ros/package.xml, config/*.yaml
#   <prefix>/lib/barrel_ros/<exe>                                    (one per console script)
# with <prefix> = .venv. pip puts console scripts in .venv/bin, so lib/barrel_ros/<exe> are
# links to them. Re-running is cheap: requirements are reinstalled only when they change, the
# package itself always (it is not an editable install: those write no ament index).
#
# Usage: scripts/setup.sh [--dev]     (--dev adds the test and lint tools)
set -euo pipefail

# pip's warnings about this machine's index configuration are noise; keep them in a log and
# show it only when pip fails.
pip_quiet() {
  local log
  log="$(mktemp)"
  if ! "$venv/bin/python" -m pip "$@" >"$log" 2>&1; then
    grep -v "^WARNING: Location" "$log" >&2
    rm -f "$log"
    echo "barrel_ros setup: pip $* failed" >&2
    return 1
  fi
  rm -f "$log"
}

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
python="${PYTHON:-python3}"
req="$root/requirements.txt"
[[ "${1:-}" == "--dev" ]] && req="$root/requirements-dev.txt"

if [[ ! -x "$venv/bin/python" ]]; then
  echo "barrel_ros setup: creating $venv" >&2
  "$python" -m venv "$venv"
  pip_quiet install --upgrade 'pip==25.3' 'setuptools==79.0.1' 'wheel==0.45.1'
fi

stamp="$venv/.requirements-$(basename "$req").sha256"
digest="$(cat "$root/requirements.txt" "$req" | sha256sum | cut -d' ' -f1)"
if [[ ! -f "$stamp" || "$(cat "$stamp")" != "$digest" ]]; then
  echo "barrel_ros setup: installing $(basename "$req")" >&2
  # (compiled at install, not at first import: where PYTHONDONTWRITEBYTECODE is set, as on
  # this project's CI machine, nothing compiled later is kept, and every process would compile
  # every module it imports, every time. pip compiles one file after another; compileall on
  # both cores writes the same files: 40 s for the install, against pip's own 53 s)
  pip_quiet install --no-compile -r "$req"
  "$venv/bin/python" -m compileall -q -j 0 "$venv" >/dev/null
  echo "$digest" > "$stamp"
fi

# The package itself: a regular (non-editable) install, then the lib/barrel_ros links.
pip_quiet install --no-deps --no-build-isolation --force-reinstall "$root"
"$venv/bin/python" - "$venv" <<'PY'
import os
import sys
from importlib.metadata import distribution

venv = sys.argv[1]
lib = os.path.join(venv, 'lib', 'barrel_ros')
os.makedirs(lib, exist_ok=True)
names = [ep.name for ep in distribution('barrel_ros').entry_points if ep.group == 'console_scripts']
for stale in os.listdir(lib):
    if stale not in names:
        os.remove(os.path.join(lib, stale))
for name in names:
    link = os.path.join(lib, name)
    if os.path.lexists(link):
        os.remove(link)
    os.symlink(os.path.join('..', '..', 'bin', name), link)
PY
