# Source this file (`. scripts/env.sh`) before building: it points tch's build at the PyTorch
# installed in the repository's .venv, whose libtorch the binaries then find through an rpath.
_setpoint_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
export LIBTORCH_USE_PYTORCH=1
case ":$PATH:" in
  *":$_setpoint_root/.venv/bin:"*) ;;
  *) export PATH="$_setpoint_root/.venv/bin:$PATH" ;;
esac
unset _setpoint_root
