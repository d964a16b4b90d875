# Source this file (`source env.sh`) for a shell with the TaSPL-ROS environment:
# the project's virtual environment, ROS 2 Jazzy from its wheels, and the
# colcon workspace overlay. `make setup` creates what it points at.
_taspl_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
if [ ! -f "$_taspl_root/.venv/.setup-ok" ] || [ ! -f "$_taspl_root/ros2_ws/install/local_setup.sh" ]; then
  echo "env.sh: the environment is not set up yet; run 'make setup' in $_taspl_root" >&2
  return 1 2>/dev/null || exit 1
fi
export VIRTUAL_ENV="$_taspl_root/.venv"
case ":$PATH:" in *":$VIRTUAL_ENV/bin:"*) ;; *) export PATH="$VIRTUAL_ENV/bin:$PATH" ;; esac
# The wheels install ROS 2 into the venv prefix; it has no setup script of its own.
case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
case ":${CMAKE_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *) export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;; esac
case ":${LD_LIBRARY_PATH:-}:" in *":$VIRTUAL_ENV/lib:"*) ;; *) export LD_LIBRARY_PATH="$VIRTUAL_ENV/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" ;; esac
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# The workspace overlay: puts each package's lib/<pkg> executables, Python
# modules and generated message libraries in reach.
COLCON_CURRENT_PREFIX="$_taspl_root/ros2_ws/install" . "$_taspl_root/ros2_ws/install/local_setup.sh"
for _taspl_pkg in "$_taspl_root"/ros2_ws/install/*/; do
  _taspl_pkg="${_taspl_pkg%/}/lib/$(basename "$_taspl_pkg")"
  [ -d "$_taspl_pkg" ] || continue
  case ":$PATH:" in *":$_taspl_pkg:"*) ;; *) PATH="$_taspl_pkg:$PATH" ;; esac
done
export PATH
unset _taspl_root _taspl_pkg
