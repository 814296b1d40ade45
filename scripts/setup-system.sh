#!/usr/bin/env bash
# Installs the Debian packages the build and the tests need, if they are missing.
# binutils: nm (export checks); python3-venv: the test venv (setup-python.sh);
# libclang-dev: the `fmi` importer crate (fmi-sys) generates its bindings with bindgen, which
#   loads libclang at build time; the root package's binary needs it;
# gcc: fmi-sys compiles a small C logger shim (cc crate);
# fonts-dejavu-core: the font the binary draws its PNG figures' labels with;
# gcc, valgrind: the C host harness of fmu-tests/test_hardening_harness.py and
#   scripts/valgrind.sh (compiled with gcc at test time, run under valgrind memcheck);
# chromium: fmu-tests/test_documentation.py renders the FMUs' documentation pages headless.
# zig (the linker of the FMU binaries and the wheel, for glibc 2.17) comes from PyPI (ziglang,
# cargo-zigbuild: scripts/setup-python.sh), not from Debian; Debian 12's libclang 14 serves
# bindgen under zig 0.17 (scripts/build-python.sh says what it takes). debootstrap, for
# scripts/bullseye-check.sh only, is installed by that script.
set -euo pipefail
need=()
command -v nm >/dev/null 2>&1 || need+=(binutils)
command -v cc >/dev/null 2>&1 || need+=(gcc)
# bindgen (clang-sys) looks for libclang.so / libclang-<ver>.so in the usual llvm folders.
have_libclang() {
    [ -n "${LIBCLANG_PATH:-}" ] && return 0
    local f
    for f in /usr/lib/llvm-*/lib/libclang.so /usr/lib/x86_64-linux-gnu/libclang.so \
             /usr/lib/x86_64-linux-gnu/libclang-*.so; do
        [ -e "$f" ] && return 0
    done
    return 1
}
have_libclang || need+=(libclang-dev)
[ -f /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf ] || need+=(fonts-dejavu-core)
command -v gcc >/dev/null 2>&1 || { [[ " ${need[*]} " == *" gcc "* ]] || need+=(gcc); }
command -v valgrind >/dev/null 2>&1 || need+=(valgrind)
command -v chromium >/dev/null 2>&1 || need+=(chromium)
if [ ${#need[@]} -gt 0 ]; then
    if [ "$(id -u)" -ne 0 ]; then
        echo "setup-system.sh: please install: ${need[*]} (sudo apt-get install ${need[*]})" >&2
        exit 1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq "${need[@]}" >/dev/null 2>&1 \
        || { echo "setup-system.sh: apt-get install ${need[*]} failed" >&2; exit 1; }
fi
