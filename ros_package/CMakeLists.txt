# The ROS package of the node: an ament_cmake wrapper around the repository's cargo project. It
# needs nothing beyond ament_cmake and cargo (no colcon-cargo or cargo-ament-build, which are not
# in every ROS install and cannot build offline from a fresh clone), builds into the repository's
# own target dir (the one `cargo run`, the tests and CI use, so nothing is compiled twice) and
# installs the executable where `ros2 run` looks (lib/particle_sim/), the launch file, the
# parameters and the RViz config under share/particle_sim/, and the package into the ament index.
cmake_minimum_required(VERSION 3.16)
project(particle_sim NONE)

find_package(ament_cmake REQUIRED)

get_filename_component(REPO "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)
set(CARGO_TARGET_DIR "${REPO}/target" CACHE PATH "cargo's target dir (shared with cargo run and the tests)")
find_program(CARGO cargo HINTS "$ENV{CARGO_HOME}/bin" "$ENV{HOME}/.cargo/bin" REQUIRED)

add_custom_target(particle_sim_binary ALL
  COMMAND ${CMAKE_COMMAND} -E env "CARGO_TARGET_DIR=${CARGO_TARGET_DIR}"
          "${CARGO}" build --release --locked --bin particle_sim
  WORKING_DIRECTORY "${REPO}"
  COMMENT "cargo build --release (target dir ${CARGO_TARGET_DIR})"
  USES_TERMINAL)

install(PROGRAMS "${CARGO_TARGET_DIR}/release/particle_sim" DESTINATION lib/${PROJECT_NAME})
install(DIRECTORY launch config rviz DESTINATION share/${PROJECT_NAME})

ament_package()
