/*!
What the node publishes besides parameter events: each output one file and one line of
`outputs!` below. An [`Output`] says its rate (the node setting that gives it, or a fixed one),
what the steps must compute for it ([`Needs`]), and how it publishes when due; the loop keeps
the list and one timer rule ([`Schedule`]): an output whose rate is above zero is due once a
period, a rate raised takes effect within its new period, a turn more than a period late runs
the missed event at once. Removing a line removes the output and nothing else.

Outputs share what one of them makes for others through the [`Turn`]: the camera's frames
([`camera::Frames`]: images and depth points come from the same frame) and the clouds' counts
([`CloudCounts`]: the stats and the status line report them).
*/

use std::sync::atomic::AtomicU64;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ros2_client::Node;

use crate::render::CameraView;
use crate::ros::inputs::colliders::TfColliders;
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::names::Names;
use crate::ros::wire::Time;
use crate::ros::NodeError;
use crate::sim::Simulation;

/// Declares each output's module and makes the list the loop serves, in this order.
macro_rules! outputs {
    ($( $module:ident :: $ty:ident ),* $(,)?) => {
        $( pub mod $module; )*

        /// Every output, made for the node `setup` describes.
        pub fn all(setup: &mut Setup) -> Result<Vec<Box<dyn Output>>, NodeError> {
            Ok(vec![ $( Box::new($module::$ty::new(setup)?) as Box<dyn Output>, )* ])
        }
    };
}

pub mod writer;

outputs! {
    frames::StaticFrames,
    markers::Markers,
    collider_tf::ColliderTf,
    cloud::Cloud,
    clock::ClockOutput,
    camera::Images,
    depth_points::DepthPoints,
    wrench::Wrenches,
    entity_wrench::EntityWrenches,
    stats::StatsOutput,
    status::Status,
}

/// What an output is made with.
pub struct Setup<'a> {
    /// The node, for publishers.
    pub node: &'a mut Node,
    /// Topic names (namespace, remappings).
    pub names: &'a Names<'a>,
    /// The settings at start.
    pub settings: &'a NodeSettings,
    /// The fixed camera, and whether it colours by speed.
    pub camera: CameraView,
    /// The clouds' counts, shared by the outputs that report them.
    pub counts: Arc<CloudCounts>,
}

/// What the clouds have done, for the outputs that report it (stats, the status line).
#[derive(Debug, Default)]
pub struct CloudCounts {
    /// Clouds written so far.
    pub published: AtomicU64,
    /// Points in the last cloud written.
    pub points: AtomicU64,
    /// Subscribers matched to the cloud at its last publication.
    pub subscribers: AtomicU64,
}

/// What an output is given each turn.
pub struct Turn<'a> {
    /// The simulation.
    pub sim: &'a mut Simulation,
    /// The settings in force.
    pub settings: &'a NodeSettings,
    /// The stamp of the state now (its simulated time under `use_sim_time`).
    pub stamp: Time,
    /// The node, for publishers made as they are needed and subscriber counts.
    pub node: &'a mut Node,
    /// Topic names.
    pub names: &'a Names<'a>,
    /// The collider bodies and the TF buffer they are placed through.
    pub colliders: &'a TfColliders,
    /// The camera's frames.
    pub frames: &'a mut camera::Frames,
    /// The run state when not playing (`paused`, `stopped`), for the status line.
    pub state: Option<&'static str>,
    /// The particles were replaced or the time went back since the last turn: rates measured
    /// before are not theirs.
    pub restarted: bool,
    /// Warnings to log (within the node's rate bound) and send to `/rosout`.
    pub said: Vec<String>,
    /// Settings to turn off (an output that cannot run), with the reason.
    pub off: Vec<(&'static str, String)>,
}

/// What the steps must compute for the outputs (the loop asks the simulation for the union).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Needs {
    /// The colliders' impulses, summed over every step.
    pub impulses: bool,
}

/// A periodic output.
pub trait Output {
    /// Its rate now, Hz (0: off): the node setting that gives it, or a fixed one.
    fn rate(&self, settings: &NodeSettings) -> f64;

    /// What the steps must compute for it.
    fn needs(&self) -> Needs {
        Needs::default()
    }

    /// Whether it is due at once when a reply promised a change (the next cloud shows it).
    fn follows_changes(&self) -> bool {
        false
    }

    /// Due now: publishes, or asks for what it publishes when it comes back.
    fn due(&mut self, turn: &mut Turn);

    /// Every turn: takes what came back (a packed cloud, a frame).
    fn poll(&mut self, _turn: &mut Turn) {}

    /// The node stops.
    fn stop(&mut self) {}
}

/// The outputs and when each is next due: the one timer rule.
pub struct Schedule {
    outputs: Vec<(Box<dyn Output>, Instant)>,
}

impl Schedule {
    /// Every output due now.
    pub fn new(outputs: Vec<Box<dyn Output>>, now: Instant) -> Self {
        Self { outputs: outputs.into_iter().map(|o| (o, now)).collect() }
    }

    /// Serves every output whose period has come (the ones that follow changes at once when
    /// `changed`), then lets each take what came back.
    pub fn serve(&mut self, turn: &mut Turn, now: Instant, changed: bool) {
        for (o, next) in &mut self.outputs {
            let hz = o.rate(turn.settings);
            if hz <= 0.0 {
                continue;
            }
            if changed && o.follows_changes() {
                *next = now;
            }
            // A rate just raised counts from now, not from the old period's end.
            *next = crate::ros::pacing::at_most_one_period(*next, now, hz);
            if now >= *next {
                o.due(turn);
                *next = crate::ros::pacing::next_after(*next, now, hz);
            }
        }
        turn.frames.poll(&mut turn.off);
        for (o, _) in &mut self.outputs {
            o.poll(turn);
        }
    }

    /// What the steps must compute for the outputs on now.
    pub fn needs(&self, s: &NodeSettings) -> Needs {
        let on = self.outputs.iter().filter(|(o, _)| o.rate(s) > 0.0);
        Needs { impulses: on.into_iter().any(|(o, _)| o.needs().impulses) }
    }

    /// How long until the next output is due, from `now`.
    pub fn until_next(&self, now: Instant, s: &NodeSettings) -> Duration {
        let next = self.outputs.iter().filter(|(o, _)| o.rate(s) > 0.0).map(|(_, t)| *t).min();
        next.map_or(Duration::from_millis(100), |t| t.saturating_duration_since(now))
    }

    /// Stops every output.
    pub fn stop(&mut self) {
        for (o, _) in &mut self.outputs {
            o.stop();
        }
    }
}
