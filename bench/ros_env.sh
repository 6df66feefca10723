# Sourced by the ROS benchmarks (ros_bench.sh, cloud_ceiling.sh): a Fast DDS profile with 64 MiB
# UDP buffers for rclpy, the ROS variables, and the machine-wide socket buffer ceilings raised for
# the run (not writable inside the namespace) and put back on exit.
mkdir -p target
cat > target/fastdds_big_buffers.xml <<'XML'
<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>udp_big</transport_id>
      <type>UDPv4</type>
      <sendBufferSize>67108864</sendBufferSize>
      <receiveBufferSize>67108864</receiveBufferSize>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="big_buffers" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>udp_big</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
XML
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp ROS_DISTRO=kilted ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONUNBUFFERED=1
export ROS_LOG_DIR=$PWD/target/ros-logs FASTDDS_DEFAULT_PROFILES_FILE=$PWD/target/fastdds_big_buffers.xml
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
# Socket buffer ceilings are machine-wide (not writable inside the namespace): raise them for the
# run and put them back afterwards.
old_r=$(sysctl -n net.core.rmem_max) old_w=$(sysctl -n net.core.wmem_max)
sysctl -qw net.core.rmem_max=67108864 net.core.wmem_max=67108864 || echo "could not raise socket buffer limits"
trap 'sysctl -qw net.core.rmem_max=$old_r net.core.wmem_max=$old_w' EXIT
