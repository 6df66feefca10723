cmake_minimum_required(VERSION 3.16)
project(simulation_interfaces)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(std_msgs REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Bounds.msg"
  "msg/EntityCategory.msg"
  "msg/EntityFilters.msg"
  "msg/EntityInfo.msg"
  "msg/EntityState.msg"
  "msg/Resource.msg"
  "msg/Result.msg"
  "msg/SimulationState.msg"
  "msg/SimulatorFeatures.msg"
  "msg/TagsFilter.msg"
  "srv/DeleteEntity.srv"
  "srv/GetEntities.srv"
  "srv/GetEntityBounds.srv"
  "srv/GetEntityInfo.srv"
  "srv/GetEntityState.srv"
  "srv/GetSimulatorFeatures.srv"
  "srv/GetSimulationState.srv"
  "srv/ResetSimulation.srv"
  "srv/SetEntityState.srv"
  "srv/SetSimulationState.srv"
  "srv/SpawnEntity.srv"
  "srv/StepSimulation.srv"
  DEPENDENCIES geometry_msgs std_msgs
)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
