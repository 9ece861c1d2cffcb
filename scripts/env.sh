# Sourced by the other scripts: the build environment for the tch bindings (libtorch from the
# project's .venv). Binaries carry an rpath to libtorch and need none of this to run.
_setpoint_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export LIBTORCH_USE_PYTORCH=1
export PATH="$_setpoint_root/.venv/bin:$PATH"
unset _setpoint_root
