#!/usr/bin/env bash
# Create <repo>/.venv and install fmu-tests/requirements.txt (exact pins).
# Idempotent: skips the install when the stamp holds the same requirements hash.
# Quiet except for errors. Works on a fresh Debian machine with only python3
# (installs python3-venv with apt-get when `python3 -m venv` cannot work).
set -euo pipefail

script_dir="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(git -C "$script_dir" rev-parse --show-toplevel 2>/dev/null || (cd "$script_dir/.." && pwd))"
venv="$root/.venv"
req="$root/fmu-tests/requirements.txt"
stamp="$venv/.requirements.sha256"
py="${PYTHON:-python3}"

if ! command -v "$py" >/dev/null 2>&1; then
    echo "setup-python.sh: $py not found" >&2
    exit 1
fi
if [ ! -f "$req" ]; then
    echo "setup-python.sh: $req not found" >&2
    exit 1
fi

want="$( (cat "$req"; "$py" -c 'import sys; print(sys.version)') | sha256sum | cut -d' ' -f1)"

if [ -x "$venv/bin/python" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] \
   && "$venv/bin/python" -c 'import fmpy, numpy, scipy, pytest, pandas, dask, distributed, maturin, ziglang, auditwheel, elftools' >/dev/null 2>&1 \
   && [ -x "$venv/bin/cargo-zigbuild" ]; then
    exit 0
fi

venv_works() {
    local tmp
    tmp="$(mktemp -d)"
    if "$py" -m venv "$tmp/v" >/dev/null 2>&1 && [ -x "$tmp/v/bin/pip" ]; then
        rm -rf "$tmp"; return 0
    fi
    rm -rf "$tmp"; return 1
}

# a venv made by another interpreter version is rebuilt
if [ -x "$venv/bin/python" ]; then
    vv="$("$venv/bin/python" -c 'import sys; print(sys.version)' 2>/dev/null || true)"
    pv="$("$py" -c 'import sys; print(sys.version)')"
    [ "$vv" = "$pv" ] || rm -rf "$venv"
fi

if [ ! -x "$venv/bin/python" ] || [ ! -x "$venv/bin/pip" ]; then
    if ! venv_works; then
        # Debian's python3 splits venv/ensurepip into python3-venv (python3.X-venv).
        if command -v apt-get >/dev/null 2>&1; then
            ver="$("$py" -c 'import sys; print(f"{sys.version_info[0]}.{sys.version_info[1]}")')"
            export DEBIAN_FRONTEND=noninteractive
            apt-get update -qq >/dev/null 2>&1 || true
            apt-get install -y -qq "python${ver}-venv" >/dev/null 2>&1 \
                || apt-get install -y -qq python3-venv >/dev/null
        else
            echo "setup-python.sh: '$py -m venv' does not work and apt-get is unavailable" >&2
            exit 1
        fi
    fi
    rm -rf "$venv"
    "$py" -m venv "$venv"
fi

export PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INPUT=1
"$venv/bin/python" -m pip install -q -r "$req"
echo "$want" > "$stamp"
