#!/usr/bin/env bash
# Installs the Debian packages the build and the tests need, if they are missing.
# binutils: nm (export checks); python3-venv: the test venv.
set -euo pipefail
need=()
command -v nm >/dev/null 2>&1 || need+=(binutils)
if [ ${#need[@]} -gt 0 ]; then
    if [ "$(id -u)" -ne 0 ]; then
        echo "setup-system.sh: please install: ${need[*]} (sudo apt-get install ${need[*]})" >&2
        exit 1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/dev/null
    apt-get install -y -qq "${need[@]}" >/dev/null
fi
