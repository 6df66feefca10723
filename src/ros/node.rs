/*!
The node: [`run`] sets it up (signals, simulation, participant, parameters, inputs, services,
the outputs), then one loop drains the inputs, steps the simulation at the realtime factor
([`crate::ros::pacing`]), serves the outputs that are due ([`crate::ros::outputs::Schedule`]),
and sleeps until the next step or output is due.
*/

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use log::{error, info, warn};
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{ros2, rosout, Context, Node, NodeName, NodeOptions};

use crate::ros::inputs::colliders::TfColliders;
use crate::ros::inputs::entity_poses::EntityPoses;
use crate::ros::inputs::Inputs;
use crate::ros::log_limit::LogLimit;
use crate::ros::outputs::camera::Frames;
use crate::ros::outputs::{self, CloudCounts, Schedule, Setup, Turn};
use crate::ros::pacing::{RealtimeClock, StatsWindow};
use crate::ros::params::services::ParamServices;
use crate::ros::params::settings::NodeSettings;
use crate::ros::params::{self, Loaded};
use crate::ros::services::commands::Commands;
use crate::ros::services::entities::EntityServices;
use crate::ros::services::simulation::Control;
use crate::ros::start::node_config::NodeConfig;
use crate::ros::wire;
use crate::ros::wire::names::Names;
use crate::ros::wire::qos;
use crate::ros::NodeError;
use crate::sim::Simulation;

/// A ros2-client error as a set-up error.
fn ros_err(e: impl std::fmt::Debug) -> NodeError {
    NodeError::Ros(format!("{e:?}"))
}

/// The loop's step chunk is sized from the step rate of this long a window.
const PACE_WINDOW: Duration = Duration::from_millis(500);

/// Runs the node until SIGINT/SIGTERM (or the configured duration).
pub fn run(cfg: NodeConfig) -> Result<(), NodeError> {
    // Termination flag first, so a signal during set-up is not lost.
    let term = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        // A second signal while the first waits for a long step ends the process at once.
        signal_hook::flag::register_conditional_shutdown(sig, 130, term.clone()).map_err(|e| NodeError::Ros(e.to_string()))?;
        signal_hook::flag::register(sig, term.clone()).map_err(|e| NodeError::Ros(e.to_string()))?;
    }
    let sim = cfg.scene.open_realtime(cfg.settings.realtime_factor / cfg.scene.params.dt as f64)?;
    let mut node = open_node(&cfg, &sim)?;
    let names = Names { namespace: &cfg.namespace, node: &cfg.node_name, remaps: &cfg.ros.remaps };
    let counts = Arc::new(CloudCounts::default());
    let mut setup = Setup { node: &mut node, names: &names, settings: &cfg.settings, camera: cfg.camera, counts };
    let outputs = outputs::all(&mut setup)?;
    let inputs = Inputs::new(&names, &mut node, &qos::reliable())?;
    let tf_colliders = TfColliders::new(&names, &mut node, &cfg.settings)?;
    let services =
        ParamServices::new(&mut node, &names, &cfg.settings.robot_description_topic, cfg.sphere_access.clone(), cfg.meshes.clone())?;
    let control = Control::new(&names, &mut node)?;
    let entities = EntityServices::new(&names, &mut node, cfg.meshes.clone())?;
    let commands = Commands::new(&names, &mut node)?;
    spawn_spinner(&mut node)?;

    let fq = node.fully_qualified_name();
    let status = outputs::status::status_line(&names, &fq, &cfg.settings, &sim);
    info!("{status}");
    rosout!(node, ros2::LogLevel::Info, "{}", status);
    let now = Instant::now();
    let mut lp = Loop {
        clock: RealtimeClock::new(now, sim.sim_time(), cfg.settings.realtime_factor),
        pace: StatsWindow::new(now, sim.step_count(), sim.sim_time(), 0),
        sim,
        settings: cfg.settings.clone(),
        inputs,
        tf_colliders,
        entity_poses: EntityPoses::default(),
        services,
        control,
        entities,
        commands,
        outputs: Schedule::new(outputs, now),
        frames: Frames::new(cfg.camera),
        chunk: 1,
        step_cost: 0.0,
        restarted: false,
        warnings: LogLimit::new(now),
        node,
    };
    let result = lp.run(&names, &term, cfg.duration);
    lp.outputs.stop();
    drop(lp); // the node last (see `Loop`), which stops the spinner
    info!("{fq}: shut down");
    result
}

/// The participant (on loopback alone where the discovery range says so) and the node, every
/// parameter declared with its value (ros2-client's store mirrors ours for
/// `/parameter_events`; the services are ours, `params::services`).
fn open_node(cfg: &NodeConfig, sim: &Simulation) -> Result<Node, NodeError> {
    let mut dpb = DomainParticipantBuilder::new(cfg.domain_id);
    if crate::ros::start::participant::localhost_only() {
        dpb = dpb.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let ctx = Context::from_domain_participant(dpb.build().map_err(ros_err)?).map_err(ros_err)?;
    let mut opts = NodeOptions::new().enable_rosout(true).start_parameter_services(false);
    for name in params::names() {
        opts = opts.declare_parameter(name, params::value_of(sim.params(), &cfg.settings, name));
    }
    ctx.new_node(NodeName::new(&cfg.namespace, &cfg.node_name).map_err(ros_err)?, opts).map_err(ros_err)
}

/// The running node's state.
struct Loop {
    sim: Simulation,
    /// The node settings in force (the parameters' other half is the simulation's).
    settings: NodeSettings,
    inputs: Inputs,
    /// Collider spheres on TF frames.
    tf_colliders: TfColliders,
    /// The kinematic entities' pose topics.
    entity_poses: EntityPoses,
    services: ParamServices,
    /// Playing, paused, stopped; a step request in progress.
    control: Control,
    /// The standard's entity services.
    entities: EntityServices,
    /// reset, drop_ball, set_particle_count as services.
    commands: Commands,
    /// Every output and when each is due.
    outputs: Schedule,
    /// The camera's frames (the images and depth points share them).
    frames: Frames,
    /// Simulated time against wall time.
    clock: RealtimeClock,
    /// The step rate's window, which sizes the chunk.
    pace: StatsWindow,
    /// Steps per turn (about [`pacing::TURN`] of them).
    chunk: u64,
    /// Wall seconds one particle's step took in the last `step` call (0: not measured; GPU
    /// steps are queued, so theirs reads low).
    step_cost: f64,
    /// The particles were replaced since the last turn: the step rate measured before is not theirs.
    restarted: bool,
    /// The warnings' rate bound.
    warnings: LogLimit,

    /// Last: fields drop in order, so every publisher, subscription and server above goes
    /// while the node's participant still runs.
    node: Node,
}

impl Loop {
    /// Logs a warning and sends it to `/rosout`, within the warnings' rate bound.
    fn warn(&mut self, msg: String) {
        let (say, held) = self.warnings.admit(Instant::now());
        for m in held.into_iter().chain(say.then_some(msg)) {
            warn!("{m}");
            rosout!(self.node, ros2::LogLevel::Warn, "{}", m);
        }
    }

    /// The stamp of the state at simulated time `sim_time`: that time under `use_sim_time`,
    /// else the wall time now.
    fn stamp(&self, sim_time: f64) -> wire::Time {
        if self.settings.use_sim_time {
            wire::Time::from_secs(sim_time)
        } else {
            wire::Time::from_system(SystemTime::now())
        }
    }

    /// Applies every input (parameter and control services, commands, topics); returns whether
    /// a client asked the simulator to quit and whether a reply promised a change (the next
    /// cloud shows it).
    fn serve_inputs(&mut self, names: &Names) -> (bool, bool) {
        let mut out = crate::ros::Effects {
            refused: self.services.serve(&self.node, &mut self.sim, &mut self.settings),
            step_cost: self.step_cost,
            ..Default::default()
        };
        self.inputs.drain(&self.node, &mut self.sim, &mut self.settings, &mut out);
        let at = self.stamp(self.sim.sim_time()).as_secs();
        self.tf_colliders.update(&mut self.sim, &self.settings, at, &mut out);
        self.entity_poses.update(names, &mut self.node, &mut self.sim, &self.tf_colliders, &self.settings.frame_id, &mut out);
        self.control.serve(&mut self.sim, &mut out);
        let stamp = self.stamp(self.sim.sim_time());
        self.entities.serve(&mut self.sim, &self.settings, stamp, &mut out);
        self.commands.serve(&mut self.sim, self.settings.ball_radius, &mut out);
        for r in out.refused {
            self.warn(r);
        }
        for m in out.said {
            info!("{m}");
            rosout!(self.node, ros2::LogLevel::Info, "{}", m);
        }
        // (An engine forgets the clouds on their way when new particles are loaded.)
        self.restarted |= out.restarted;
        (out.quit, out.publish_now)
    }

    /// The loop: one turn serves the inputs, steps what the clock (or a step request) asks,
    /// serves the outputs that are due, and sleeps until the next thing is due.
    fn run(&mut self, names: &Names, term: &AtomicBool, duration: f64) -> Result<(), NodeError> {
        let start = Instant::now();
        let over = |start: Instant| duration > 0.0 && start.elapsed().as_secs_f64() >= duration;
        while !term.load(Ordering::Relaxed) && !over(start) {
            let (quit, changed) = self.serve_inputs(names);
            if quit {
                info!("quitting (set_simulation_state)");
                break;
            }
            if self.restarted {
                self.chunk = 1;
                self.pace = StatsWindow::new(Instant::now(), self.sim.step_count(), self.sim.sim_time(), 0);
            }
            let stepped = self.step_due();
            self.serve_outputs(names, changed || stepped);
            self.pace_chunk();
            let step = if self.control.playing() {
                self.clock.idle(Instant::now(), self.sim.sim_time(), self.sim.params().dt as f64)
            } else {
                Duration::from_millis(1)
            };
            std::thread::sleep(step.min(self.outputs.until_next(Instant::now(), &self.settings)));
        }
        Ok(())
    }

    /// Serves the outputs that are due (those that follow changes at once when `changed`), then
    /// what they asked: the settings they turned off, the sums the steps must compute.
    fn serve_outputs(&mut self, names: &Names, changed: bool) {
        let stamp = self.stamp(self.sim.sim_time());
        let state = (!self.control.playing()).then(|| self.control.state.name());
        let mut turn = Turn {
            sim: &mut self.sim,
            settings: &self.settings,
            stamp,
            node: &mut self.node,
            names,
            colliders: &self.tf_colliders,
            frames: &mut self.frames,
            state,
            restarted: std::mem::take(&mut self.restarted),
            said: Vec::new(),
            off: Vec::new(),
        };
        self.outputs.serve(&mut turn, Instant::now(), changed);
        let (said, off) = (std::mem::take(&mut turn.said), std::mem::take(&mut turn.off));
        for s in said {
            self.warn(s);
        }
        for (setting, why) in off {
            self.warn(format!("{why}; {setting} set to 0"));
            let zero = [(setting.to_string(), ros2_client::ParameterValue::Double(0.0))];
            let _ = params::apply(&self.node, &mut self.sim, &mut self.settings, &zero, &Loaded::default());
        }
        let needs = self.outputs.needs(&self.settings);
        if let Err(e) = self.sim.measure_wrenches(needs.impulses) {
            self.warn(format!("wrenches: {e}"));
        }
    }

    /// Steps what is due: at the realtime factor while playing, else the steps a
    /// `step_simulation` asked for. Returns whether a step request was answered (the next cloud
    /// shows the state the reply promised).
    fn step_due(&mut self) -> bool {
        let now = Instant::now();
        let playing = self.control.playing();
        let n = if playing {
            self.clock.set_factor(now, self.sim.sim_time(), self.settings.realtime_factor);
            self.clock.due(now, self.sim.sim_time(), self.sim.params().dt as f64, self.chunk)
        } else {
            // Paused: only asked-for steps, as fast as the turn allows; wall time does not
            // accumulate a backlog.
            self.clock = RealtimeClock::new(now, self.sim.sim_time(), self.settings.realtime_factor);
            self.control.steps_due(self.chunk.max(64))
        };
        if n == 0 {
            return false;
        }
        let t = Instant::now();
        let failed = self.sim.step(n.min(u32::MAX as u64) as u32).err().map(|e| e.to_string());
        self.step_cost = t.elapsed().as_secs_f64() / (n as f64 * self.sim.len().max(1) as f64);
        if let Some(e) = &failed {
            error!("step failed: {e}");
            std::thread::sleep(Duration::from_millis(50));
        }
        !playing && self.control.stepped(&mut self.sim, n, failed)
    }

    /// Sizes the steps of a turn from the step rate of the last [`PACE_WINDOW`].
    fn pace_chunk(&mut self) {
        let now = Instant::now();
        if self.pace.age(now) >= PACE_WINDOW {
            self.chunk = self.pace.roll(now, self.sim.step_count(), self.sim.sim_time(), 0).chunk();
        }
    }
}

/// Runs discovery and parameter events on a thread of their own.
fn spawn_spinner(node: &mut Node) -> Result<(), NodeError> {
    let spinner = node.spinner().map_err(ros_err)?;
    std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            if let Err(e) = smol::block_on(spinner.spin()) {
                error!("ROS spinner stopped: {e:?}");
            }
        })
        .map(|_| ())
        .map_err(|e| NodeError::Ros(e.to_string()))
}
