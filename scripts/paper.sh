#!/usr/bin/env bash
# The main job on a fresh Debian machine with Rust: install what the build needs, build and
# pack the FMUs with the native master (cargo build --release), then run the paper's
# closed-loop scenarios through the FMUs: prints Table 1 beside the paper's cells and writes
# the CSV trajectories, the figures (Figs. 2-9) and table1.txt/.csv into the output folder.
# Usage: bash scripts/paper.sh [OUT_DIR]      (default: out/paper)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${1:-out/paper}"

echo "== setup (system packages: libclang for the fmi importer's bindings, a font for figures)"
bash scripts/setup-system.sh

echo "== build and pack the FMUs and the native master (cargo build --release)"
cargo build --release --locked

echo "== paper: Table 1 and figures through CraneController.fmu + CranePlant.fmu"
cargo run --release --locked -q -- paper --out "$out"
