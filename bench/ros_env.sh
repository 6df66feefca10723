# Sourced by the ROS benchmarks (ros_bench.sh, cloud_ceiling.sh): a Fast DDS profile with 64 MiB
# UDP buffers for rclpy, the ROS variables, and the machine-wide socket buffer ceilings raised for
# the run (not writable inside the namespace) and put back on exit.
mkdir -p target
python3 tests/e2e/fastdds_profile.py target/fastdds_big_buffers.xml 67108864
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp ROS_DISTRO=kilted ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONUNBUFFERED=1
export ROS_LOG_DIR=$PWD/target/ros-logs FASTDDS_DEFAULT_PROFILES_FILE=$PWD/target/fastdds_big_buffers.xml
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
# Socket buffer ceilings are machine-wide (not writable inside the namespace): raise them for the
# run and put them back afterwards.
old_r=$(sysctl -n net.core.rmem_max) old_w=$(sysctl -n net.core.wmem_max)
sysctl -qw net.core.rmem_max=67108864 net.core.wmem_max=67108864 || echo "could not raise socket buffer limits"
trap 'sysctl -qw net.core.rmem_max=$old_r net.core.wmem_max=$old_w' EXIT
