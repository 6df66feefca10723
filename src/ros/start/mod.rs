/*!
What the node starts with: [`ros_args`] parses `--ros-args` as launch_ros passes it, and
[`node_config`] validates everything (scene, settings, `--params-file`, `-p`, names, domain) before
anything is opened.
*/

pub mod node_config;
pub mod participant;
pub mod ros_args;
