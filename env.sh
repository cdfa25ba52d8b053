# Source this file (`source env.sh`) for a shell where `ros2`, every node and tool of the project
# work: the venv active, the colcon overlay sourced, the ament index including the venv's message
# packages, and DDS discovery kept on this machine unless you widen it.
_hrm_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
if [ ! -x "$_hrm_root/.venv/bin/python" ] || [ ! -f "$_hrm_root/ros_ws/install/local_setup.bash" ]; then
  echo "env.sh: not set up yet; run 'make setup' (or 'make test') in $_hrm_root first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_hrm_root/.venv/bin/activate"
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
# colcon's setup scripts read unset variables: source them with nounset off (make runs `-u`).
case $- in *u*) _hrm_nounset=1; set +u ;; *) _hrm_nounset= ;; esac
# shellcheck disable=SC1091
source "$_hrm_root/ros_ws/install/local_setup.bash"
[ -n "$_hrm_nounset" ] && set -u
unset _hrm_nounset
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export HRM_ROOT="$_hrm_root"
export HRM_KEY_FILE="${HRM_KEY_FILE:-$HOME/.config/hrm_ground_test/operator.key}"
case ":$PATH:" in
  *":$_hrm_root/ros_ws/install/hrm_planner/lib/hrm_planner:"*) ;;
  *) export PATH="$_hrm_root/ros_ws/install/hrm_planner/lib/hrm_planner:$PATH" ;;
esac
unset _hrm_root
