/*!
The node: [`run`] sets it up (signals, simulation, participant, parameters, topics, threads),
then one loop drains the inputs, steps the simulation at the realtime factor
([`crate::ros::pacing`]), and publishes clouds, images and stats ([`crate::ros::outputs::publish`]).
*/

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use log::{error, info, warn};
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{ros2, rosout, Context, Node, NodeName, NodeOptions, Publisher};

use crate::ros::inputs::colliders::TfColliders;
use crate::ros::inputs::Inputs;
use crate::ros::log_limit::LogLimit;
use crate::ros::outputs::markers::SceneMarkers;
use crate::ros::outputs::publish::{stats_message, CameraPublishers, CameraTopics, Clouds};
use crate::ros::outputs::wrench::Wrenches;
use crate::ros::pacing::{self, Rates, RealtimeClock, StatsWindow};
use crate::ros::params;
use crate::ros::params::services::ParamServices;
use crate::ros::params::settings::NodeSettings;
use crate::ros::services::commands::Commands;
use crate::ros::services::simulation::Control;
use crate::ros::start::node_config::NodeConfig;
use crate::ros::topics::{self, ros_err, Names};
use crate::ros::wire;
use crate::ros::NodeError;
use crate::sim::Simulation;
use crate::stats::Stats;

/// Stats message rate, Hz.
const STATS_RATE: f64 = 2.0;

/// A status line (rates, realtime factor achieved and asked) goes to the log this often.
const STATUS_EVERY: Duration = Duration::from_secs(5);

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

    let mut dpb = DomainParticipantBuilder::new(cfg.domain_id);
    if topics::localhost_only() {
        dpb = dpb.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let ctx = Context::from_domain_participant(dpb.build().map_err(ros_err)?).map_err(ros_err)?;
    // Every parameter declared with its value (ros2-client's store mirrors ours for
    // /parameter_events); the services are ours (param_services.rs).
    let mut opts = NodeOptions::new().enable_rosout(true).start_parameter_services(false);
    for name in params::names() {
        opts = opts.declare_parameter(name, params::value_of(sim.params(), &cfg.settings, name));
    }
    let mut node = ctx.new_node(NodeName::new(&cfg.namespace, &cfg.node_name).map_err(ros_err)?, opts).map_err(ros_err)?;

    let names = Names { namespace: &cfg.namespace, node: &cfg.node_name, ros: &cfg.ros };
    let (cloud_qos, reliable) = (topics::cloud_qos(cfg.settings.qos), topics::reliable());
    let clouds = Clouds::start(names.publisher(&mut node, "particles", &cloud_qos)?)?;
    let stats_pub = names.publisher(&mut node, "stats", &reliable)?;
    let clock_pub = names.publisher(&mut node, "/clock", &topics::clock())?;
    let camera_publishers = CameraPublishers {
        color: [names.publisher(&mut node, "color/image", &cloud_qos)?, names.publisher(&mut node, "image", &cloud_qos)?],
        color_info: [names.publisher(&mut node, "color/camera_info", &cloud_qos)?, names.publisher(&mut node, "camera_info", &cloud_qos)?],
        depth: names.publisher(&mut node, "depth/image", &cloud_qos)?,
        depth_info: names.publisher(&mut node, "depth/camera_info", &cloud_qos)?,
        points: names.publisher(&mut node, "depth/points", &cloud_qos)?,
    };
    let camera = CameraTopics::new(camera_publishers, cfg.camera.0, cfg.camera.1);
    let tf_static = names.publisher(&mut node, "/tf_static", &topics::latched())?;
    let markers = SceneMarkers::new(names.publisher(&mut node, "markers", &topics::latched())?);
    let tf_pub = names.publisher(&mut node, "/tf", &topics::tf())?;
    let inputs = Inputs::new(&names, &mut node, &reliable)?;
    let tf_colliders = TfColliders::new(&names, &mut node, &cfg.settings)?;
    let services = ParamServices::new(&mut node, cfg.sphere_access.clone())?;
    let control = Control::new(&names, &mut node)?;
    let commands = Commands::new(&names, &mut node)?;
    topics::spawn_spinner(&mut node)?;

    let status = crate::ros::outputs::publish::status_line(&cfg, &node.fully_qualified_name(), &sim);
    info!("{status}");
    rosout!(node, ros2::LogLevel::Info, "{}", status);
    let fq = node.fully_qualified_name();
    let mut lp = Loop {
        sim,
        node,
        settings: cfg.settings.clone(),
        inputs,
        tf_colliders,
        services,
        control,
        commands,
        clouds,
        stats_pub,
        clock_pub,
        camera,
        tf_static,
        tf_parent: String::new(),
        markers,
        wrenches: Wrenches::default(),
        names: (cfg.namespace.clone(), cfg.node_name.clone(), cfg.ros.clone()),
        tf_pub,
        step_cost: 0.0,
        restarted: false,
        last_stats: None,
        status: StatsWindow::new(Instant::now(), 0, 0.0, 0),
        warnings: LogLimit::new(Instant::now()),
    };
    let result = lp.run(&term, cfg.duration);
    lp.clouds.stop();
    drop(lp); // the node last (see `Loop`), which stops the spinner
    info!("{fq}: shut down");
    result
}

/// The running node's state.
struct Loop {
    sim: Simulation,
    /// The node settings in force (the parameters' other half is the simulation's).
    settings: NodeSettings,
    inputs: Inputs,
    /// Collider spheres on TF frames.
    tf_colliders: TfColliders,
    services: ParamServices,
    /// Playing, paused, stopped; a step request in progress.
    control: Control,
    /// reset, drop_ball, set_particle_count as services.
    commands: Commands,
    clouds: Clouds,
    stats_pub: Publisher<wire::SimStats>,
    clock_pub: Publisher<wire::Clock>,
    camera: CameraTopics,
    /// The camera frame relative to the cloud's frame.
    tf_static: Publisher<crate::ros::wire::TfMessage>,
    /// The parent frame `/tf_static` was last written with.
    tf_parent: String,
    /// The colliders and the box for RViz.
    markers: SceneMarkers,
    /// The contact wrench of every link.
    wrenches: Wrenches,
    /// Namespace, node name and remappings, for the topics made as links come.
    names: (String, String, crate::ros::start::ros_args::RosArgs),
    /// The spheres' poses, with every cloud when `collider_tf` is on.
    tf_pub: Publisher<crate::ros::wire::TfMessage>,
    /// Wall seconds one particle's step took in the last `step` call (0: not measured; GPU
    /// steps are queued, so theirs reads low).
    step_cost: f64,
    /// The particles were replaced since the last turn: the step rate measured before is not theirs.
    restarted: bool,
    /// The last statistics and grid overflow (of a copy of the state taken at the stats rate).
    last_stats: Option<(Stats, u32)>,
    /// The window of the status line (its own, [`STATUS_EVERY`] long).
    status: StatsWindow,
    /// The warnings' rate bound.
    warnings: LogLimit,

    /// Last: fields drop in order, so every publisher, subscription and server above goes
    /// while the node's participant still runs.
    node: Node,
}

/// When the loop's next events are due, and its step pacing.
struct Schedule {
    /// Simulated time against wall time.
    clock: RealtimeClock,
    /// The stats message's window.
    window: StatsWindow,
    /// Steps per turn (about [`pacing::TURN`] of them).
    chunk: u64,
    next_pub: Instant,
    next_image: Instant,
    next_clock: Instant,
    next_stats: Instant,
    next_wrench: Instant,
    next_points: Instant,
}

impl Schedule {
    /// Everything due now (the stats after their period), one step per turn to begin with.
    fn new(now: Instant, sim: &Simulation, factor: f64) -> Self {
        Self {
            clock: RealtimeClock::new(now, sim.sim_time(), factor),
            window: StatsWindow::new(now, sim.step_count(), sim.sim_time(), 0),
            chunk: 1,
            next_pub: now,
            next_image: now,
            next_clock: now,
            next_wrench: now,
            next_points: now,
            next_stats: now + Duration::from_secs_f64(1.0 / STATS_RATE),
        }
    }

    /// The particles were replaced: one step per turn until the new count's rate is measured.
    fn restart(&mut self, sim: &Simulation, published: u64) {
        self.chunk = 1;
        self.window = StatsWindow::new(Instant::now(), sim.step_count(), sim.sim_time(), published);
    }

    /// A rate just raised counts from now, not from the old period's end.
    fn follow_rates(&mut self, now: Instant, s: &NodeSettings) {
        self.next_pub = pacing::at_most_one_period(self.next_pub, now, s.publish_rate);
        self.next_image = pacing::at_most_one_period(self.next_image, now, s.image_rate);
        self.next_clock = pacing::at_most_one_period(self.next_clock, now, s.clock_rate);
        self.next_wrench = pacing::at_most_one_period(self.next_wrench, now, s.wrench_rate);
    }

    /// How long to sleep at `now`: until the next step is due, but not past the next cloud,
    /// image, `/clock` or stats message (a turn every 2 ms missed high publish rates).
    fn sleep(&self, now: Instant, sim: &Simulation, s: &NodeSettings, playing: bool) -> Duration {
        let step = if playing { self.clock.idle(now, sim.sim_time(), sim.params().dt as f64) } else { Duration::from_millis(1) };
        let mut wake = self.next_pub.min(self.next_stats);
        if s.image_rate > 0.0 {
            wake = wake.min(self.next_image);
        }
        if s.clock_rate > 0.0 {
            wake = wake.min(self.next_clock);
        }
        if s.wrench_rate > 0.0 {
            wake = wake.min(self.next_wrench);
        }
        step.min(wake.saturating_duration_since(now))
    }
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

    /// Applies every input (parameter and control services, commands, topics); true when a
    /// client asked the simulator to quit. A change a reply promised moves `next_pub` to now.
    fn serve_inputs(&mut self, next_pub: &mut Instant) -> bool {
        let mut out = crate::ros::Effects {
            refused: self.services.serve(&self.node, &mut self.sim, &mut self.settings),
            step_cost: self.step_cost,
            ..Default::default()
        };
        self.inputs.drain(&self.node, &mut self.sim, &mut self.settings, &mut out);
        let at = self.stamp(self.sim.sim_time()).as_secs();
        self.tf_colliders.update(&mut self.sim, &self.settings, at, &mut out);
        if let Err(e) = self.sim.measure_wrenches(self.settings.wrench_rate > 0.0) {
            out.refused.push(format!("wrench_rate: {e}"));
        }
        self.control.serve(&mut self.sim, &mut out);
        self.commands.serve(&mut self.sim, self.settings.ball_radius, &mut out);
        for r in out.refused {
            self.warn(r);
        }
        // (An engine forgets the clouds on their way when new particles are loaded.)
        if out.restarted {
            self.restarted = true;
        }
        if out.publish_now {
            *next_pub = Instant::now();
        }
        out.quit
    }

    /// The loop: one turn serves the inputs, republishes the scene's frames and markers when
    /// they changed, steps what the clock (or a step request) asks, publishes what is due,
    /// rolls the stats, and sleeps until the next thing is due.
    fn run(&mut self, term: &AtomicBool, duration: f64) -> Result<(), NodeError> {
        let start = Instant::now();
        let mut due = Schedule::new(start, &self.sim, self.settings.realtime_factor);
        let over = |start: Instant| duration > 0.0 && start.elapsed().as_secs_f64() >= duration;
        while !term.load(Ordering::Relaxed) && !over(start) {
            if self.serve_inputs(&mut due.next_pub) {
                info!("quitting (set_simulation_state)");
                break;
            }
            if self.tf_parent != self.settings.frame_id {
                self.publish_static_frames();
            }
            let stamp = self.stamp(self.sim.sim_time());
            self.markers.publish_if_changed(self.sim.params(), &self.sim.packed_bodies().spheres, &self.settings.frame_id, stamp);
            if std::mem::take(&mut self.restarted) {
                due.restart(&self.sim, self.clouds.published.load(Ordering::Relaxed));
            }
            let playing = self.control.playing();
            self.step_due(&mut due, playing);
            let now = Instant::now();
            due.follow_rates(now, &self.settings);
            self.publish_due(&mut due, now);
            if now >= due.next_stats {
                let rates = due.window.roll(now, self.sim.step_count(), self.sim.sim_time(), self.clouds.published.load(Ordering::Relaxed));
                self.publish_stats(&rates);
                // The next message's statistics: in place where the engine can, else a copy of
                // the state, on its way while stepping.
                match self.sim.stats_in_place() {
                    Some(s) => self.last_stats = Some(s),
                    None => {
                        if let Err(e) = self.sim.request_snapshot() {
                            error!("readback: {e}");
                        }
                    }
                }
                due.chunk = rates.chunk();
                due.next_stats = now + Duration::from_secs_f64(1.0 / STATS_RATE);
            }
            std::thread::sleep(due.sleep(Instant::now(), &self.sim, &self.settings, playing));
        }
        Ok(())
    }

    /// Steps what is due: at the realtime factor while playing, else the steps a
    /// `step_simulation` asked for (a reply promised moves the next cloud to now).
    fn step_due(&mut self, due: &mut Schedule, playing: bool) {
        let now = Instant::now();
        let n = if playing {
            due.clock.set_factor(now, self.sim.sim_time(), self.settings.realtime_factor);
            due.clock.due(now, self.sim.sim_time(), self.sim.params().dt as f64, due.chunk)
        } else {
            // Paused: only asked-for steps, as fast as the turn allows; wall time does not
            // accumulate a backlog.
            due.clock = RealtimeClock::new(now, self.sim.sim_time(), self.settings.realtime_factor);
            self.control.steps_due(due.chunk.max(64))
        };
        if n == 0 {
            return;
        }
        let t = Instant::now();
        let failed = self.sim.step(n.min(u32::MAX as u64) as u32).err().map(|e| e.to_string());
        self.step_cost = t.elapsed().as_secs_f64() / (n as f64 * self.sim.len().max(1) as f64);
        if let Some(e) = &failed {
            error!("step failed: {e}");
            std::thread::sleep(Duration::from_millis(50));
        }
        if !playing && self.control.stepped(&mut self.sim, n, failed) {
            // The next cloud shows the state the reply promised.
            due.next_pub = now;
        }
    }

    /// The cloud (with the spheres on `/tf` when asked), `/clock` and the camera, each when
    /// due; a finished snapshot goes to the cloud thread.
    fn publish_due(&mut self, due: &mut Schedule, now: Instant) {
        if now >= due.next_pub {
            if self.settings.collider_tf {
                self.publish_collider_tf();
            }
            let stamp = self.stamp(self.sim.sim_time());
            self.clouds.ask(&mut self.sim, stamp, &self.settings);
            due.next_pub = pacing::next_after(due.next_pub, now, self.settings.publish_rate);
        }
        if let Err(e) = self.camera.poll() {
            self.image_failed(e);
        }
        if self.settings.clock_rate > 0.0 && now >= due.next_clock {
            // The time of the state the simulation holds, paused or not.
            let clock = wire::Clock { clock: wire::Time::from_secs(self.sim.sim_time()) };
            if let Err(e) = self.clock_pub.publish(clock) {
                log::debug!("clock not written: {e:?}");
            }
            due.next_clock = pacing::next_after(due.next_clock, now, self.settings.clock_rate);
        }
        if self.settings.depth_points_rate > 0.0 && now >= due.next_points {
            self.camera.points_due = true;
            due.next_points = pacing::next_after(due.next_points, now, self.settings.depth_points_rate);
        }
        if self.settings.image_rate > 0.0 && now >= due.next_image {
            self.request_image();
            due.next_image = pacing::next_after(due.next_image, now, self.settings.image_rate);
        }
        if self.settings.wrench_rate > 0.0 && now >= due.next_wrench {
            self.publish_wrenches();
            due.next_wrench = pacing::next_after(due.next_wrench, now, self.settings.wrench_rate);
        }
        self.clouds.collect(&mut self.sim);
        match self.sim.poll_snapshot() {
            Ok(Some(s)) => self.last_stats = Some((Stats::of(&s.particles), s.grid_overflow)),
            Ok(None) => {}
            Err(e) => error!("readback: {e}"),
        }
    }

    /// A frame of the state now, through the fixed camera or the one on `camera_frame` (looked
    /// up at the state's time).
    fn request_image(&mut self) {
        let stamp = self.stamp(self.sim.sim_time());
        let s = &self.settings;
        let frame = s.camera_frame.clone();
        let pose = if frame.is_empty() { Ok(None) } else { self.tf_colliders.pose_of(&frame, &s.frame_id, stamp.as_secs()).map(Some) };
        let size = (s.image_width, s.image_height, s.image_fov);
        match self.camera.request_at(&mut self.sim, stamp, &frame, size, pose) {
            Ok(Some(say)) => self.warn(say),
            Ok(None) => {}
            Err(e) => self.image_failed(e),
        }
    }

    /// `/tf_static`: the camera frame in the cloud's frame (again when `frame_id` changes).
    fn publish_static_frames(&mut self) {
        self.tf_parent = self.settings.frame_id.to_string();
        let t = self.camera.transform(&self.tf_parent, self.stamp(self.sim.sim_time()));
        if let Err(e) = self.tf_static.publish(crate::ros::wire::TfMessage { transforms: vec![t] }) {
            log::debug!("tf_static not written: {e:?}");
        }
    }

    /// Every link's wrench since the last, stamped as the state.
    fn publish_wrenches(&mut self) {
        let impulses = match self.sim.take_impulses() {
            Ok(i) => i,
            Err(e) => return error!("wrenches: {e}"),
        };
        let (ns, node_name, ros) = &self.names;
        let names = Names { namespace: ns, node: node_name, ros };
        let sources: Vec<_> = self.tf_colliders.placed().collect();
        let stamp = self.stamp(self.sim.sim_time());
        if let Err(e) = self.wrenches.publish(&names, &mut self.node, &impulses, &sources, &self.settings.frame_id, stamp) {
            error!("wrenches: {e}");
        }
    }

    /// The spheres' poses on `/tf` in the cloud's frame, stamped as the state: the parameter's
    /// and each one-sphere body's (a robot's links have their own frames).
    fn publish_collider_tf(&mut self) {
        use crate::ros::inputs::colliders::BodySource;
        let singles = self.tf_colliders.sources().zip(self.sim.bodies()).filter(|(s, _)| !matches!(s, BodySource::Link { .. }));
        let centers: Vec<glam::Vec3> = std::iter::once(self.sim.params().collider_center)
            .chain(singles.filter_map(|(_, b)| b.spheres.first().map(|s| s.center)))
            .collect();
        let m = crate::ros::outputs::frames::collider_transforms(&centers, &self.settings.frame_id, self.stamp(self.sim.sim_time()));
        if let Err(e) = self.tf_pub.publish(m) {
            log::debug!("tf not written: {e:?}");
        }
    }

    fn image_failed(&mut self, e: crate::error::SimError) {
        self.warn(format!("image not rendered ({e}); image_rate set to 0"));
        let off = [("image_rate".to_string(), ros2_client::ParameterValue::Double(0.0))];
        let _ = params::apply(&self.node, &mut self.sim, &mut self.settings, &off, &params::Loaded::default());
    }

    fn publish_stats(&mut self, rates: &Rates) {
        log::debug!("stats: {rates:?}");
        if self.status.age(Instant::now()) >= STATUS_EVERY {
            let published = self.clouds.published.load(Ordering::Relaxed);
            let r = self.status.roll(Instant::now(), self.sim.step_count(), self.sim.sim_time(), published);
            let state = (!self.control.playing()).then(|| format!("{:?}", self.control.state).to_lowercase());
            let subscribers = self.clouds.subscribers(&self.node);
            info!("{}", crate::ros::outputs::publish::status_report(&r, self.settings.realtime_factor, subscribers, state.as_deref()));
        }
        let stamp = self.stamp(self.sim.sim_time());
        if let Err(e) = self.stats_pub.publish(stats_message(
            &self.sim,
            stamp,
            rates,
            self.last_stats,
            self.clouds.points.load(Ordering::Relaxed) as u32,
        )) {
            log::debug!("stats not written: {e:?}");
        }
    }
}
