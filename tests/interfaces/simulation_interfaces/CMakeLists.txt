cmake_minimum_required(VERSION 3.16)
project(simulation_interfaces)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Result.msg"
  "msg/SimulationState.msg"
  "msg/SimulatorFeatures.msg"
  "srv/GetSimulatorFeatures.srv"
  "srv/GetSimulationState.srv"
  "srv/SetSimulationState.srv"
  "srv/ResetSimulation.srv"
  "srv/StepSimulation.srv"
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
