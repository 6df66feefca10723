/*!
The node's services other than parameters: [`simulation`] (the simulation_interfaces standard:
state, reset, step, features) and [`commands`] (`particle_sim_msgs`: drop a ball, set the
particle count).
*/

pub mod commands;
pub mod simulation;
