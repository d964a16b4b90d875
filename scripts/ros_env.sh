# The base environment: the project's venv and the ROS 2 Jazzy prefix that its
# wheels install into the venv (that prefix has no setup script of its own).
# Sourced by env.sh and scripts/setup.sh; expects $TASPL_ROOT.
export VIRTUAL_ENV="${TASPL_VENV:-$TASPL_ROOT/.venv}"
_taspl_prepend() {  # _taspl_prepend VAR DIR: put DIR first in VAR once
  case ":${!1:-}:" in *":$2:"*) ;; *) export "$1=$2${!1:+:${!1}}" ;; esac
}
_taspl_prepend PATH "$VIRTUAL_ENV/bin"
_taspl_prepend AMENT_PREFIX_PATH "$VIRTUAL_ENV"
_taspl_prepend CMAKE_PREFIX_PATH "$VIRTUAL_ENV"
_taspl_prepend LD_LIBRARY_PATH "$VIRTUAL_ENV/lib"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
