/*!
The node's services other than parameters: [`simulation`] (the simulation_interfaces standard:
state, reset, step, features; [`entities`] and [`spawn`]: its entity services) and [`commands`] (`particle_sim_msgs`: drop a ball, set the
particle count).
*/

pub mod commands;
pub mod entities;
pub mod simulation;
pub mod spawn;
