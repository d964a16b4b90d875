# `source env.sh`: a shell with everything TaSPL-ROS needs: the project's
# virtual environment, ROS 2 Jazzy from its wheels and the colcon workspace
# overlay, so `learner`, `sim`, ... are on PATH and taspl_msgs is importable.
# `make setup` creates what it points at.
TASPL_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
if [ ! -f "$TASPL_ROOT/.venv/.setup-ok" ] || [ ! -f "$TASPL_ROOT/ros2_ws/install/.build-ok" ]; then
  echo "env.sh: TaSPL-ROS is not set up (or a set-up did not finish); run 'make setup' in $TASPL_ROOT" >&2
  return 1 2>/dev/null || exit 1
fi
export TASPL_ROOT
. "$TASPL_ROOT/scripts/ros_env.sh"
# colcon's overlay: each package's Python modules and generated message libraries.
COLCON_CURRENT_PREFIX="$TASPL_ROOT/ros2_ws/install" . "$TASPL_ROOT/ros2_ws/install/local_setup.sh"
# The pip world's equivalent of `ros2 run <pkg> <exe>`: lib/<pkg>/ on PATH.
for _taspl_pkg in "$TASPL_ROOT"/ros2_ws/install/*/; do
  _taspl_pkg="${_taspl_pkg%/}/lib/$(basename "$_taspl_pkg")"
  [ -d "$_taspl_pkg" ] && _taspl_prepend PATH "$_taspl_pkg"
done
unset _taspl_pkg
