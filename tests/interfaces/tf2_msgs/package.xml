<?xml version="1.0"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.0</version>
  <description>
    The message of the ROS 2 tf2_msgs package (public repository ros2/geometry2) that carries
    /tf and /tf_static, for the rclpy tests: no wheel ships it. Same package, type and field
    names as the standard, so its type is the standard's on the wire.
  </description>
  <maintainer email="maintainers@particle-sim.invalid">particle_sim maintainers</maintainer>
  <license>BSD-3-Clause</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
