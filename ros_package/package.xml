<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>particle_sim</name>
  <version>0.1.0</version>
  <description>
    GPU particle simulation (the uniform-grid DEM of NVIDIA's CUDA particles sample) as a ROS 2
    node publishing sensor_msgs/PointCloud2. The executable is the repository's Rust binary,
    built by cargo from the repository root (see CMakeLists.txt).
  </description>
  <maintainer email="maintainers@particle-sim.invalid">particle_sim maintainers</maintainer>
  <license>MIT</license>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <exec_depend>particle_sim_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
