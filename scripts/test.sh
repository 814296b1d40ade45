#!/usr/bin/env bash
# Runs every test of the project on a fresh machine: sets up what the tests need (Python venv
# with pinned FMPy & co., system packages), builds and packs the FMUs, runs the Rust tests and
# then the FMU tests through FMPy. Exits non-zero on the first failing part.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

echo "== setup"
bash scripts/setup-system.sh
bash scripts/setup-python.sh

echo "== build and pack the FMUs (cargo build --release)"
cargo build --release --locked

echo "== Rust tests (cargo test --workspace --release)"
cargo test --workspace --release --locked

echo "== FMU tests through FMPy (pytest fmu-tests)"
.venv/bin/python -m pytest -c fmu-tests/pytest.ini fmu-tests -q -p no:cacheprovider
