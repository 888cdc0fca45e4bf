#!/usr/bin/env bash
# The Python package's check: a fresh virtual environment, `pip install ./python` (maturin
# builds the extension module; numpy, pytest and trimesh come from PyPI), then its pytest suite,
# which compares its images with the command line's (target/release/machband).
# Usage: python/run-tests.sh [pytest arguments]
set -euo pipefail
cd "$(dirname "$0")/.."

# Python 3 with venv and ensurepip (Debian splits them into python3-venv): installed with
# apt where missing (needs root and the network).
if ! python3 -c "import venv, ensurepip" >/dev/null 2>&1; then
    if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
        apt-get update && apt-get install -y --no-install-recommends python3 python3-venv
    else
        echo "python3 with venv is needed: install python3-venv" >&2
        exit 1
    fi
fi

venv="${MACHBAND_VENV:-target/python-venv}"
rm -rf "$venv"
python3 -m venv "$venv"
# pip builds in this tree: cargo's target/ (the workspace's) is reused between runs.
# trimesh: Scene.from_trimesh's tests (an optional import of the package, not a dependency);
# OpenEXR: the AOV tests read the command line's EXR layers with it (a wheel, no build).
"$venv/bin/python" -m pip install --quiet ./python pytest numpy trimesh OpenEXR

# The oracle: the command line of this tree (a no-op where `cargo test --release` built it).
cargo build --release --locked --bin machband
"$venv/bin/python" -m pytest -q python/tests "$@"
