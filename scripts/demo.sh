#!/usr/bin/env bash
# The main job: `setpoint demo` on the embedded SQLite, after whatever set-up is missing
# (scripts/setup.sh: the venv with libtorch and the release build; quick when already done).
# Arguments go to `setpoint demo` (see `scripts/demo.sh --help`).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
exec target/release/setpoint demo "$@"
