<?xml version="1.0"?>
<package format="3">
  <name>visualization_msgs</name>
  <version>5.5.0</version>
  <description>
    The marker messages of the ROS 2 visualization_msgs package (public repository
    ros2/common_interfaces: Marker, MarkerArray and the two types they use), for the rclpy tests:
    no wheel ships them. Same package, type, field and constant names as the standard, so they
    are the standard's types on the wire.
  </description>
  <maintainer email="maintainers@particle-sim.invalid">particle_sim maintainers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
