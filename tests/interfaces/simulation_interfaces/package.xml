<?xml version="1.0"?>
<package format="3">
  <name>simulation_interfaces</name>
  <version>2.1.0</version>
  <description>
    The part of the ROS 2 standard simulation_interfaces (public repository
    ros-simulation/simulation_interfaces, release 2.1.0) that particle_sim serves, for the rclpy
    tests: no wheel ships it. Same package, type, field and constant names as the standard, so
    its types are the standard's on the wire.
  </description>
  <maintainer email="maintainers@particle-sim.invalid">particle_sim maintainers</maintainer>
  <license>Apache-2.0</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>geometry_msgs</depend>
  <depend>std_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
