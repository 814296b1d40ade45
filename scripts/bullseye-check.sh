#!/usr/bin/env bash
# Loads both packed FMUs on an older Linux: a Debian 11 "bullseye" chroot (glibc 2.31) made with
# `debootstrap --variant=minbase`, and compares what they compute there with the same runs on
# this machine, bit for bit. Not part of scripts/test.sh (the chroot is a download of about
# 100 MB and needs root); run it by hand after `cargo build --release`:
#
#   bash scripts/bullseye-check.sh [--fmu-dir DIR] [--chroot DIR]
#
# The host is fmu-tests/harness/harness.c, compiled by zig against glibc 2.17 (so the same
# binary runs on both sides): it dlopens the unzipped FMUs, instantiates both, runs the G1
# closed loop (published exponent rule, Gauss-Seidel, h = 1 ms) and prints its metrics and an
# FNV-1a digest of the bits of every value it read (trace=1: every row). Two runs: 1000 steps (t_end = 1 s) and the
# whole 20 s. It prints how many rows are bit-identical and, per signal, the largest difference
# relative to the signal's largest magnitude. Exit 0 when both sides run and agree to 1e-9
# relative, 1 when a side fails or they differ by more.
# The chroot is kept (default /var/tmp/crane-bullseye) and reused by the next run.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
fmu_dir="$root/target/fmu"
chroot_dir=/var/tmp/crane-bullseye
while [ $# -gt 0 ]; do
    case "$1" in
        --fmu-dir) fmu_dir="$2"; shift 2 ;;
        --chroot) chroot_dir="$2"; shift 2 ;;
        *) echo "usage: $0 [--fmu-dir DIR] [--chroot DIR]" >&2; exit 2 ;;
    esac
done
if [ "$(id -u)" -ne 0 ]; then
    echo "bullseye-check.sh: debootstrap and chroot need root" >&2
    exit 2
fi
for f in CraneController CranePlant; do
    [ -f "$fmu_dir/$f.fmu" ] || { echo "bullseye-check.sh: $fmu_dir/$f.fmu is missing: run cargo build --release" >&2; exit 2; }
done
py="$root/.venv/bin/python"
"$py" -m ziglang version >/dev/null 2>&1 \
    || { echo "bullseye-check.sh: zig (ziglang) is missing: run bash scripts/setup-python.sh" >&2; exit 2; }

if ! command -v debootstrap >/dev/null 2>&1; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq debootstrap >/dev/null
fi
if [ ! -x "$chroot_dir/usr/bin/env" ] || [ ! -f "$chroot_dir/etc/debian_version" ]; then
    echo "== debootstrap --variant=minbase bullseye $chroot_dir"
    rm -rf "$chroot_dir"
    debootstrap --variant=minbase bullseye "$chroot_dir" >"$chroot_dir.log" 2>&1 \
        || { tail -20 "$chroot_dir.log" >&2; echo "bullseye-check.sh: debootstrap failed" >&2; exit 1; }
fi

work="$chroot_dir/crane"
rm -rf "$work"
mkdir -p "$work"
# -D_GNU_SOURCE: RTLD_NOLOAD, as the harness asks for it
"$py" -m ziglang cc -target x86_64-linux-gnu.2.17 -std=c11 -O2 -o "$work/harness" \
    "$root/fmu-tests/harness/harness.c" -ldl -lm
for f in CraneController CranePlant; do
    mkdir -p "$work/$f"
    (cd "$work/$f" && "$py" -m zipfile -e "$fmu_dir/$f.fmu" .)
done

echo "host:     $(getconf GNU_LIBC_VERSION), $(. /etc/os-release && echo "$PRETTY_NAME")"
echo "bullseye: $(chroot "$chroot_dir" getconf GNU_LIBC_VERSION), $(. "$chroot_dir/etc/os-release" && echo "$PRETTY_NAME")"
for lib in CraneController CranePlant; do
    max="$(objdump -T "$work/$lib/binaries/linux64/$lib.so" | grep -o 'GLIBC_[0-9.]*' | sort -uV | tail -1)"
    echo "$lib.so: newest version reference $max"
done

status=0
for t_end in 1 20; do
    args=(loop /crane/CraneController /crane/CranePlant "t_end=$t_end" rule=2 dist=1 m=12 p_d=15 trace=1)
    (cd "$chroot_dir" && "$work/harness" "${args[@]/#\/crane/$work}" >"$work/host-$t_end.txt" 2>&1) || true
    chroot "$chroot_dir" /crane/harness "${args[@]}" >"$work/bullseye-$t_end.txt" 2>&1 || true
    steps="$(sed -n 's/^steps=//p' "$work/host-$t_end.txt")"
    echo "== G1 closed loop, t_end = $t_end s ($steps steps of both FMUs; rows of x, x_dot, theta, theta_dot, d, phi_d, F, phi_d_hat)"
    grep -E '^(status|steps|x_end|theta_end|F_end|theta_res|digest)=' "$work/bullseye-$t_end.txt" | sed 's/^/  bullseye /'
    grep -E '^(x_end|theta_end|F_end|theta_res|digest)=' "$work/host-$t_end.txt" | sed 's/^/  host     /'
    if ! grep -q '^status=ok$' "$work/host-$t_end.txt" || ! grep -q '^status=ok$' "$work/bullseye-$t_end.txt"; then
        status=1
        echo "  FAILED:"; grep -v '^row ' "$work/bullseye-$t_end.txt" | sed 's/^/  bullseye: /' | head -20
        continue
    fi
    # every row's values, compared as doubles
    "$py" - "$work/host-$t_end.txt" "$work/bullseye-$t_end.txt" <<'PY' || status=1
import sys
names = ["x", "x_dot", "theta", "theta_dot", "d", "phi_d", "F", "phi_d_hat"]
def rows(path):
    return [[float.fromhex(v) for v in line.split()[2:]] for line in open(path) if line.startswith("row ")]
a, b = rows(sys.argv[1]), rows(sys.argv[2])
assert len(a) == len(b) and a, (len(a), len(b))
same_rows = sum(ra == rb for ra, rb in zip(a, b))
first = next((i for i, (ra, rb) in enumerate(zip(a, b)) if ra != rb), None)
print(f"  rows bit-identical: {same_rows} of {len(a)}" + ("" if first is None else f" (first difference at row {first})"))
worst = 0.0
for j, name in enumerate(names):
    scale = max(abs(r[j]) for r in a) or 1.0
    diff = max(abs(ra[j] - rb[j]) for ra, rb in zip(a, b))
    worst = max(worst, diff / scale)
    print(f"    {name:9s} max |host - bullseye| = {diff:.3e}  relative to max |{name}| = {scale:.4g}: {diff / scale:.2e}")
print(f"  largest relative difference: {worst:.2e}")
sys.exit(0 if worst <= 1e-9 else 1)
PY
done
exit $status
