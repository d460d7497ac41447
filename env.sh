# Source this file (`. env.sh`) for a shell with the project's ROS 2 environment:
# the .venv, the ament prefix of the wheels and the ros2_ws overlay.
_sc_top=$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)
if [ ! -f "$_sc_top/ros2_ws/install/setup.sh" ]; then
  echo "env.sh: run 'make setup' first" >&2
else
  export VIRTUAL_ENV="$_sc_top/.venv"
  export PATH="$VIRTUAL_ENV/bin:$PATH"
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  export COLCON_CURRENT_PREFIX="$_sc_top/ros2_ws/install"
  # shellcheck disable=SC1091
  . "$_sc_top/ros2_ws/install/setup.sh"
  export RMW_IMPLEMENTATION=${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}
fi
unset _sc_top
