"""The Fast DDS profile that gives a reader (or writer) large UDP buffers: one definition for the
tests (conftest.py's `big_buffers_env`) and the benchmarks that start their own readers
(bench/frozen_reader.py), and from the shell (bench/ros_env.sh):

    python3 tests/e2e/fastdds_profile.py PATH SIZE
"""
import sys
from pathlib import Path


def big_buffers_profile(size):
    """Profile XML: UDPv4 send and receive buffers of `size` bytes, the default participant's."""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors><transport_descriptor>
    <transport_id>udp_big</transport_id><type>UDPv4</type>
    <sendBufferSize>{size}</sendBufferSize><receiveBufferSize>{size}</receiveBufferSize>
  </transport_descriptor></transport_descriptors>
  <participant profile_name="big_buffers" is_default_profile="true"><rtps>
    <userTransports><transport_id>udp_big</transport_id></userTransports>
    <useBuiltinTransports>false</useBuiltinTransports>
  </rtps></participant>
</profiles>
"""


def write_profile(path, size):
    """Writes the profile to `path`; the environment entry that names it."""
    Path(path).write_text(big_buffers_profile(size))
    return {"FASTDDS_DEFAULT_PROFILES_FILE": str(path)}


if __name__ == "__main__":
    write_profile(sys.argv[1], int(sys.argv[2]))
