# shellcheck shell=bash
# The environment every process of this workspace runs with. Source it:
#     source tools/env.sh
# The Makefile sources it in every target. Each value is a default: what you set wins.
_grasp_ws="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# DDS stays on this machine unless you say otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Camera frames need a shared-memory segment larger than Fast DDS's default (docs/dds.md).
# GRASP_DDS_PROFILE chooses the profile: single_host (the default: UDP on loopback only) or
# multi_host (UDP between hosts too, for a graph split over hosts: docs/deployment.md).
if [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ] && [ -z "${FASTDDS_DEFAULT_PROFILES_FILE:-}" ]; then
  case "${GRASP_DDS_PROFILE:-single_host}" in
    single_host|'') _grasp_profile=fastdds_shm.xml ;;
    multi_host) _grasp_profile=fastdds_multihost.xml ;;
    *) echo "tools/env.sh: GRASP_DDS_PROFILE=$GRASP_DDS_PROFILE: choose single_host or multi_host;" \
         "using single_host" >&2
       _grasp_profile=fastdds_shm.xml ;;
  esac
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_grasp_ws/src/grasp_bringup/config/$_grasp_profile"
  export FASTDDS_DEFAULT_PROFILES_FILE="$FASTRTPS_DEFAULT_PROFILES_FILE"
  unset _grasp_profile
fi

if [ -f "$_grasp_ws/.venv/bin/activate" ]; then
  # shellcheck disable=SC1091
  source "$_grasp_ws/.venv/bin/activate"
fi
# The ROS wheels install their packages' share/ (interfaces, ament index) into the venv:
# put it on the ament prefix path, as /opt/ros/jazzy is on a ROS install, so that
# `ros2 interface show std_srvs/srv/Trigger` and get_package_share_directory find them.
if [ -d "$_grasp_ws/.venv/share/ament_index/resource_index/packages" ]; then
  case ":${AMENT_PREFIX_PATH:-}:" in
    *":$_grasp_ws/.venv:"*) ;;
    *) export AMENT_PREFIX_PATH="$_grasp_ws/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
  esac
fi
if [ -f "$_grasp_ws/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_grasp_ws/install/setup.bash"
fi
unset _grasp_ws
