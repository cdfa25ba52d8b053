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
# DDS discovery stays on this machine unless you widen it. The one-host settings are a Fast DDS
# profile (hrm_bringup config/fastdds_localhost.xml: discovery and every socket on loopback, UDPv4
# only) with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, which leaves the transports to the
# profile: the LOCALHOST range makes rmw_fastrtps add shared memory, whose port allocation fails
# under load (hrm_bringup/hosts.py localhost_dds_environment sets the same for tests and
# benches). LOCALHOST (the default) gets them unless a profile file of your own is set
# (FASTRTPS_/FASTDDS_DEFAULT_PROFILES_FILE; Jazzy's Fast DDS 2.14 reads the first); SUBNET or
# any other range gets no profile; the split rig sets its own (hosts.py).
_hrm_profile="$_hrm_root/ros_ws/install/hrm_bringup/share/hrm_bringup/config/fastdds_localhost.xml"
if [ "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" = "$_hrm_profile" ]; then
  unset FASTRTPS_DEFAULT_PROFILES_FILE  # ours from an earlier `source env.sh`: decide again
  if [ "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" = SYSTEM_DEFAULT ]; then
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  fi
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
if [ "$ROS_AUTOMATIC_DISCOVERY_RANGE" = LOCALHOST ] && [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ] \
    && [ -z "${FASTDDS_DEFAULT_PROFILES_FILE:-}" ]; then
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_hrm_profile" ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
fi
unset _hrm_profile
export HRM_ROOT="$_hrm_root"
export HRM_KEY_FILE="${HRM_KEY_FILE:-$HOME/.config/hrm_ground_test/operator.key}"
case ":$PATH:" in
  *":$_hrm_root/ros_ws/install/hrm_planner/lib/hrm_planner:"*) ;;
  *) export PATH="$_hrm_root/ros_ws/install/hrm_planner/lib/hrm_planner:$PATH" ;;
esac
unset _hrm_root
