#!/usr/bin/env bash
# One-time set-up on a fresh machine: a project-local Python environment with PyTorch's libtorch
# (which the `tch` bindings link against), then a release build of both binaries.
set -euo pipefail
cd "$(dirname "$0")/.."

TORCH_VERSION=2.15.0
if ! .venv/bin/python -c "import torch, sys; sys.exit(torch.__version__.split('+')[0] != '$TORCH_VERSION')" 2>/dev/null; then
    echo "setup: installing torch==$TORCH_VERSION into .venv (about 5 GB)"
    python3 -m venv .venv
    .venv/bin/pip install --quiet --disable-pip-version-check "torch==$TORCH_VERSION"
fi
# shellcheck source=scripts/env.sh
source scripts/env.sh
cargo build --release --workspace --bins
echo "setup: done; binaries in target/release (setpoint, setpoint-sim)"
