#!/usr/bin/env bash
# Runs every test of the project on a fresh machine: sets up what the tests need (Python venv
# with pinned FMPy & co., system packages), builds and packs the FMUs, runs the Rust tests and
# then the FMU tests through FMPy and the tests of the Python package crane_dobc. Exits non-zero on the first failing part.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

echo "== setup"
bash scripts/setup-system.sh
bash scripts/setup-python.sh

echo "== build and pack the FMUs (cargo build --release)"
cargo build --release --locked

echo "== build and install the Python package crane_dobc into .venv (maturin)"
bash scripts/build-python.sh

echo "== Rust tests (cargo test --workspace --release)"
# crane-dobc-py is a Python extension: it cannot link a Rust test binary; its tests are the
# pytest tests of fmu-tests/test_python_package.py below.
cargo test --workspace --release --locked --exclude crane-dobc-py

echo "== FMU tests through FMPy (pytest fmu-tests)"
.venv/bin/python -m pytest -c fmu-tests/pytest.ini fmu-tests -q -p no:cacheprovider
