# Parameters of the particle_sim node, in the format launch_ros and `--params-file` take.
# `particle_sim params` lists every one with its unit, range and default.
/**:
  ros__parameters:
    publish_rate: 30.0
    realtime_factor: 1.0
    frame_id: world
    fields: rgb
    qos: reliable
    clock_rate: 100.0
    gravity: [0.0, 0.0, -9.81]
