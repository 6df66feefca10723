# State of the particle_sim node, published on `stats` at 1 Hz or more.
# Mirrored by src/ros/msgs.rs (SimStats); field order is the wire order.

# Wall-clock time of the state these statistics describe.
builtin_interfaces/Time stamp
# Steps done since start (or the last reset of the count).
uint64 step
# Simulated time, s.
float64 sim_time
# Number of particles simulated.
uint32 particle_count
# Points in the last cloud published: particle_count, or cloud_max_points when there are more.
uint32 published_points
# Simulation steps per wall-clock second, measured over the last interval.
float64 steps_per_second
# Point clouds published per second, measured over the last interval.
float64 publish_rate
# Simulated seconds per wall-clock second, measured.
float64 realtime_factor
# Mean kinetic energy per particle (mean of 0.5*|v|^2), J/kg.
float64 kinetic_energy
# Largest particle speed, m/s.
float64 max_speed
# Particles that found their cell full in the last step (atomic grid only).
uint32 grid_overflow
# Contacts of a granular law (linear, hertz_mindlin) that found none of a particle's 12 contact
# slots free, and acted without their tangential history for that step; summed since the state
# was loaded (only polydisperse sets can have any).
uint32 contact_overflow
# Backend and adapter, e.g. "gpu: NVIDIA H100 (Vulkan)" or "cpu (2 threads)".
string backend
