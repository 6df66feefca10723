/*!
Every wire type the node sends or receives, mirrored for serde (CDR): the standard messages
([`msgs`]: std, builtin_interfaces, sensor, geometry and the `particle_sim_msgs` package),
services ([`srvs`]: simulation_interfaces and `particle_sim_msgs`; [`entity_srvs`]: the standard's entity services), TF ([`tf`]) and RViz markers
([`markers`]); and the graph's facts every room uses: the QoS of each topic ([`qos`]) and the
node's names after namespace and remapping ([`names`]). No logic beyond conversions lives here.
*/

pub mod entity_srvs;
pub mod markers;
pub mod msgs;
pub mod names;
pub mod qos;
pub mod sim_msgs;
pub mod srvs;
pub mod tf;

pub use entity_srvs::*;
pub use markers::*;
pub use msgs::*;
pub use sim_msgs::*;
pub use srvs::*;
pub use tf::*;
