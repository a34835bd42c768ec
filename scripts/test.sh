#!/usr/bin/env bash
# Runs every test of hand_orientation: set-up check, rustfmt, clippy, rustdoc, Rust unit / property / integration
# tests, and the pytest suite of the Python extension that setup.sh built into .venv.
#
#   bash scripts/test.sh
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "${root}"

bash scripts/setup.sh
venv="${root}/.venv"
export PYO3_PYTHON="${venv}/bin/python"

echo "==> rustfmt"
cargo fmt --all --check

echo "==> layers (import circles, ROS names in the core, file and function sizes)"
python3 scripts/check_layers.py

echo "==> clippy"
cargo clippy --workspace --all-targets --quiet -- -D warnings

echo "==> cargo doc (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

echo "==> cargo test"
# default-members: everything but py_ext, whose cdylib links against the interpreter that loads it
cargo test --quiet

# setup.sh built the Python extension into .venv (rebuilt there when its sources changed)
echo "==> pytest"
"${venv}/bin/python" -m pytest -q tests/python
