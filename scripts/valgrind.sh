#!/usr/bin/env bash
# Runs the C host harness (fmu-tests/harness) on the packed FMUs under valgrind memcheck:
# 10 000 instantiate/free cycles of each FMU, a 20 000-step closed loop and three
# dlopen/dlclose rounds. Prints valgrind's summaries; exits non-zero if anything was definitely
# or indirectly lost or any read or write was invalid. Needs gcc and valgrind
# (scripts/setup-system.sh) and the FMUs (cargo build --release).
#   bash scripts/valgrind.sh [--cycles N] [--steps N] [--fmu-dir DIR]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
py="$root/.venv/bin/python"
[ -x "$py" ] || py=python3
exec "$py" "$root/fmu-tests/harness/host.py" valgrind "$@"
