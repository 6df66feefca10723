/*!
wgpu plumbing: the device ([`context`]), typed buffers and readback ([`buffer`]), shader sources
([`shaders`]), the simulation's storage buffers ([`buffers`]) and the GPU engine ([`engine`]).
*/

pub mod buffer;
pub mod buffers;
pub mod context;
pub mod engine;
pub mod shaders;
