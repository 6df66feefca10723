/*!
The node: [`run`] sets it up (signals, simulation, participant, parameters, topics, threads),
then one loop drains the inputs, steps the simulation at the realtime factor
([`super::pacing`]), and publishes clouds, images and stats ([`super::publish`]).
*/

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime};

use log::{error, info, warn};
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{ros2, rosout, Context, Node, NodeName, NodeOptions, Publisher};

use super::config::NodeConfig;
use super::inputs::Inputs;
use super::pacing::{Rates, RealtimeClock, StatsWindow};
use super::param_services::ParamServices;
use super::params;
use super::publish::{stats_message, Camera3d, Clouds};
use super::settings::NodeSettings;
use super::topics::{self, ros_err, Names};
use super::{msgs, NodeError};
use crate::particles::Snapshot;
use crate::sim::{open_engine, Simulation};
use crate::stats::Stats;

/// Stats message rate, Hz.
const STATS_RATE: f64 = 2.0;

/// Domain id from `ROS_DOMAIN_ID` (0 when unset), as rclcpp reads it.
fn domain_id() -> Result<u16, NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| NodeError::Setting(format!("ROS_DOMAIN_ID '{}' must be an integer 0..=232", params::short(&s)))),
        _ => Ok(0),
    }
}

/// Whether discovery stays on this host: `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (or `OFF`),
/// or the older `ROS_LOCALHOST_ONLY=1`.
fn localhost_only() -> bool {
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default().to_uppercase();
    range == "LOCALHOST" || range == "OFF" || std::env::var("ROS_LOCALHOST_ONLY").map(|v| v == "1").unwrap_or(false)
}

/// Runs the node until SIGINT/SIGTERM (or the configured duration).
pub fn run(cfg: NodeConfig) -> Result<(), NodeError> {
    // Termination flag first, so a signal during set-up is not lost.
    let term = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, term.clone()).map_err(|e| NodeError::Ros(e.to_string()))?;
    }
    let s = &cfg.scene;
    let sim = Simulation::new(open_engine(&s.engine)?, s.params, s.particles, s.grid, s.seed)?;

    let mut dpb = DomainParticipantBuilder::new(domain_id()?);
    if localhost_only() {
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
    let (cloud_qos, reliable) = (topics::cloud_qos(cfg.settings.qos()), topics::reliable());
    let clouds = Clouds::start(names.publisher(&mut node, "particles", &cloud_qos)?)?;
    let stats_pub = names.publisher(&mut node, "stats", &reliable)?;
    let (image, info) = (names.publisher(&mut node, "image", &cloud_qos)?, names.publisher(&mut node, "camera_info", &cloud_qos)?);
    let camera = Camera3d::new(image, info, cfg.camera.0, cfg.camera.1);
    let inputs = Inputs::new(&names, &mut node, &reliable)?;
    let services = ParamServices::new(&mut node)?;
    spawn_spinner(&mut node)?;

    let status = status_line(&cfg, &node, &sim);
    info!("{status}");
    rosout!(node, ros2::LogLevel::Info, "{}", status);
    let fq = node.fully_qualified_name();
    let mut lp = Loop {
        sim,
        node,
        settings: cfg.settings.clone(),
        inputs,
        services,
        clouds,
        stats_pub,
        camera,
        pending: VecDeque::new(),
        last_stats: None,
    };
    let result = lp.run(&term, cfg.duration);
    let Loop { node, clouds, .. } = lp;
    clouds.stop();
    drop(node); // stops the spinner (once; a second stop request would find it gone)
    info!("{fq}: shut down");
    result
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

/// What the node publishes and listens to, in one line.
fn status_line(cfg: &NodeConfig, node: &Node, sim: &Simulation) -> String {
    let ns = if cfg.namespace == "/" { String::new() } else { cfg.namespace.trim_end_matches('/').to_string() };
    let s = &cfg.settings;
    format!(
        "{}: {} particles on {}; publishing {ns}/particles (PointCloud2, {:?} QoS, {} Hz, frame '{}') and {ns}/stats; \
         subscribed to {ns}/collider/pose, {ns}/params[/<name>], {ns}/reset, {ns}/drop_ball, {ns}/particle_count",
        node.fully_qualified_name(),
        sim.len(),
        sim.backend_name(),
        s.qos(),
        s.publish_rate(),
        s.frame_id()
    )
}

/// The running node's state.
pub(super) struct Loop {
    pub(super) sim: Simulation,
    pub(super) node: Node,
    /// The node settings in force (the parameters' other half is the simulation's).
    pub(super) settings: NodeSettings,
    pub(super) inputs: Inputs,
    pub(super) services: ParamServices,
    clouds: Clouds,
    stats_pub: Publisher<msgs::SimStats>,
    camera: Camera3d,
    /// (step, wall-clock time) of requested snapshots.
    pub(super) pending: VecDeque<(u64, SystemTime)>,
    last_stats: Option<(Stats, u32)>,
}

impl Loop {
    /// Logs a warning and sends it to `/rosout`.
    pub(super) fn warn(&self, msg: String) {
        warn!("{msg}");
        rosout!(self.node, ros2::LogLevel::Warn, "{}", msg);
    }

    fn run(&mut self, term: &AtomicBool, duration: f64) -> Result<(), NodeError> {
        let start = Instant::now();
        let mut clock = RealtimeClock::new(start, self.sim.sim_time(), self.settings.realtime_factor());
        let mut window = StatsWindow::new(start, self.sim.step_count(), self.sim.sim_time(), 0);
        let mut chunk: u64 = 1;
        let (mut next_pub, mut next_image) = (start, start);
        let mut next_stats = start + Duration::from_secs_f64(1.0 / STATS_RATE);
        let over = |start: Instant| duration > 0.0 && start.elapsed().as_secs_f64() >= duration;
        while !term.load(Ordering::Relaxed) && !over(start) {
            self.drain_inputs();
            let now = Instant::now();
            clock.set_factor(now, self.sim.sim_time(), self.settings.realtime_factor());
            let due = clock.due(now, self.sim.sim_time(), self.sim.params().dt as f64, chunk);
            if due > 0 {
                if let Err(e) = self.sim.step(due.min(u32::MAX as u64) as u32) {
                    error!("step failed: {e}");
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
            let now = Instant::now();
            if now >= next_pub {
                match self.sim.request_snapshot() {
                    Ok(true) => self.pending.push_back((self.sim.step_count(), SystemTime::now())),
                    Ok(false) => {}
                    Err(e) => error!("readback: {e}"),
                }
                next_pub = next_after(next_pub, now, self.settings.publish_rate());
            }
            if let Err(e) = self.camera.poll() {
                self.image_failed(e);
            }
            if self.settings.image_rate() > 0.0 && now >= next_image {
                if let Err(e) = self.camera.request(&mut self.sim) {
                    self.image_failed(e);
                }
                next_image = next_after(next_image, now, self.settings.image_rate());
            }
            match self.sim.poll_snapshot() {
                Ok(Some(s)) => self.on_snapshot(s),
                Ok(None) => {}
                Err(e) => error!("readback: {e}"),
            }
            if now >= next_stats {
                let rates = window.roll(now, self.sim.step_count(), self.sim.sim_time(), self.clouds.published.load(Ordering::Relaxed));
                self.publish_stats(&rates);
                chunk = rates.chunk();
                next_stats = now + Duration::from_secs_f64(1.0 / STATS_RATE);
            }
            std::thread::sleep(clock.idle(Instant::now(), self.sim.sim_time()));
        }
        Ok(())
    }

    /// Hands a finished copy to the cloud thread, stamped with the time it was asked for.
    fn on_snapshot(&mut self, s: Snapshot) {
        while self.pending.front().is_some_and(|(step, _)| *step < s.step) {
            self.pending.pop_front();
        }
        let stamp = match self.pending.front() {
            Some((step, t)) if *step == s.step => {
                let t = *t;
                self.pending.pop_front();
                t
            }
            _ => SystemTime::now(),
        };
        let stats = Stats::of(&s.particles);
        self.last_stats = Some((stats, s.grid_overflow));
        if !stats.finite {
            error!("state at step {} has non-finite values; cloud not published (unstable parameters?)", s.step);
            return;
        }
        self.clouds.send(s, stamp, self.settings.frame_id(), self.settings.fields());
    }

    fn image_failed(&mut self, e: crate::error::SimError) {
        self.warn(format!("image not rendered ({e}); image_rate set to 0"));
        let off = [(super::settings::IMAGE_RATE.to_string(), ros2_client::ParameterValue::Double(0.0))];
        if let Ok(changed) = params::apply(&mut self.sim, &mut self.settings, &off) {
            super::param_services::mirror(&self.node, &changed);
        }
    }

    fn publish_stats(&mut self, rates: &Rates) {
        log::debug!("stats: {rates:?}");
        if let Err(e) = self.stats_pub.publish(stats_message(&self.sim, rates, self.last_stats)) {
            log::debug!("stats not written: {e:?}");
        }
    }
}

/// The next time of a periodic event at `rate` Hz after `due` (not in the past of `now`).
fn next_after(due: Instant, now: Instant, rate: f64) -> Instant {
    let period = Duration::from_secs_f64(1.0 / rate.max(1e-3));
    let next = due + period;
    if next < now {
        now + period
    } else {
        next
    }
}
