/*!
wgpu plumbing: the device ([`context`]), typed buffers, bind groups, pipelines and readback
([`resources`]), asynchronous readback ([`readback`]), shader sources ([`shaders`]), the
simulation's state on the GPU ([`state`]), the GPU engine ([`engine`]) and its clouds ([`cloud`]).
*/

pub mod cloud;
pub mod context;
pub mod engine;
pub mod readback;
pub mod resources;
pub mod shaders;
pub mod state;
