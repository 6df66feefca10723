/*!
wgpu plumbing: the device ([`context`]), typed buffers, bind groups, pipelines and readback
([`resources`]), shader sources ([`shaders`]), the simulation's state on the GPU ([`state`]) and
the GPU engine ([`engine`]).
*/

pub mod context;
pub mod engine;
pub mod resources;
pub mod shaders;
pub mod state;
