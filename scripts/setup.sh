#!/usr/bin/env bash
# One-time set-up, safe to rerun: a Python virtual environment with the PyTorch that tch 0.27
# links against, then a release build of the `setpoint` command.
set -euo pipefail
cd "$(dirname "$0")/.."
TORCH_VERSION=2.15.0
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
if ! .venv/bin/python -c "import torch, sys; sys.exit(0 if torch.__version__.split('+')[0] == '$TORCH_VERSION' else 1)" 2>/dev/null; then
  .venv/bin/pip install --upgrade pip
  .venv/bin/pip install "torch==$TORCH_VERSION"
fi
# `scripts/setup.sh --with-bench` also installs the Stable-Baselines3 reference of `setpoint bench`.
if [ "${1:-}" = "--with-bench" ] && ! .venv/bin/python -c "import stable_baselines3, gymnasium" 2>/dev/null; then
  .venv/bin/pip install "stable-baselines3==2.9.2" gymnasium
fi
# shellcheck source=scripts/env.sh
. scripts/env.sh
cargo build --release
echo "built target/release/setpoint; try: target/release/setpoint demo"
