# Every model parameter of particle_sim at once, applied atomically on the `params` topic.
# Names, units and ranges: `particle_sim params`. The fields are the rows of core/src/params.rs
# (PARAMS), in order; src/ros/wire/msgs.rs serialises them from there.

# Time step, s.
float64 dt
# Gravity, m/s^2.
geometry_msgs/Vector3 gravity
# Linear drag, 1/s.
float64 drag
# Fraction of the normal speed kept at a wall, 0..1.
float64 wall_restitution
# Particle radius, m.
float64 particle_radius
# Contact spring, 1/s^2.
float64 stiffness
# Contact dashpot, 1/s.
float64 damping
# Tangential dashpot, 1/s.
float64 shear
# Attraction between touching particles, 1/s^2.
float64 attraction
# Contact law: cuda_sample, linear or hertz_mindlin.
string contact_model
# Coulomb friction between particles (linear, hertz_mindlin).
float64 friction
# Coulomb friction of the walls and colliders.
float64 wall_friction
# Rolling resistance coefficient.
float64 rolling_friction
# Coefficient of restitution of a head-on contact (sets the dashpots).
float64 restitution
# Young's modulus of the particles and walls (hertz_mindlin), Pa.
float64 youngs_modulus
# Poisson's ratio (hertz_mindlin).
float64 poisson_ratio
# Smallest particle radius (0: all particle_radius), m.
float64 radius_min
# Named material (custom: none): sets radius, density, law, constants and dt.
string material
# Density of the particles' material, kg/m^3 (mass = density * 4/3 pi r^3).
float64 particle_density
# Centre of the collider sphere, m.
geometry_msgs/Point collider_center
# Radius of the collider sphere, m.
float64 collider_radius
# Lower corner of the world box, m.
geometry_msgs/Point world_min
# Upper corner of the world box, m.
geometry_msgs/Point world_max
