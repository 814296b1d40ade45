#!/usr/bin/env bash
# Performance of the Python package crane_dobc, printed as one table (fmu-tests/
# bench_python_package.py): crane_dobc.simulate per G1 run against the native loop, the CLI and
# an FMPy FMU2Slave loop; sweep throughput on local threads and on a 2-worker Dask LocalCluster
# against the CLI's rayon sweep (400 runs); the Dask overhead per run and per chunk.
# Usage: bash scripts/bench-python.sh [RUNS]    (about a minute; other load on the machine shows)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
target="${CARGO_TARGET_DIR:-$root/target}"
bash scripts/setup-system.sh
bash scripts/setup-python.sh
cargo build --release --locked -q
bash scripts/build-python.sh >/dev/null
cd fmu-tests
../.venv/bin/python bench_python_package.py "$target/release/crane-dobc-fmu" "$target/fmu" "${1:-400}"
