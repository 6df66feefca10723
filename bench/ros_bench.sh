#!/usr/bin/env bash
# PointCloud2 throughput benchmark (BENCHMARKS.md, "ROS"): large socket buffers, a Fast DDS profile
# with 64 MiB UDP buffers for rclpy, everything in a loopback-only network namespace.
#   bash bench/ros_bench.sh [seconds per case] [soak seconds] [only cases matching] [realtime factor at 1M]
set -euo pipefail
cd "$(dirname "$0")/.."
bash tests/setup_env.sh >/dev/null
cargo build --release --quiet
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
bash tests/e2e/netns.sh bash -c '
  sysctl net.core.rmem_max net.core.wmem_max
  .venv/bin/python bench/ros_bench.py --seconds '"${1:-10}"' --soak '"${2:-120}"' --only '"'${3:-}'"' --big-rtf '"${4:-2}"' --out target/ros_bench.json'
