/*!
The node: set-up (context, parameters, topics), then one loop that drains the subscriptions,
steps the simulation at the realtime factor, and publishes clouds and stats. Clouds are encoded
and written on a publisher thread, so a slow DDS write never delays the stepping.
*/

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime};

use glam::Vec3;
use log::{error, info, warn};
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{ros2, rosout, Context, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Subscription};

use super::msgs::{self, Typed};
use super::params::{self as rp, CloudQos, ParamUpdate};
use super::ros_args::{self, RosArgs};
use super::NodeError;
use crate::cli::RunArgs;
use crate::params::{ParamKind, ParamValue, SimParams, PARAMS};
use crate::particles::Snapshot;
use crate::pointcloud::{self, CloudFields};
use crate::scene::ResetKind;
use crate::sim::{open_engine, Simulation};
use crate::stats::Stats;

/// Stats message rate, Hz.
const STATS_RATE: f64 = 2.0;
/// A collider that got no pose for this long stops moving.
const POSE_TIMEOUT: Duration = Duration::from_millis(250);

/// Node settings that can change at run time.
#[derive(Clone, Debug)]
struct Settings {
    publish_rate: f64,
    realtime_factor: f64,
    frame_id: String,
    fields: CloudFields,
    ball_radius: u32,
    image_rate: f64,
}

struct Subs {
    pose: Subscription<msgs::Pose>,
    scalars: Vec<(&'static str, Subscription<msgs::Float32>)>,
    vectors: Vec<(&'static str, Subscription<msgs::Vector3>)>,
    all: Subscription<msgs::SimParams>,
    reset: Subscription<msgs::StringMsg>,
    drop_ball: Subscription<msgs::Point>,
    count: Subscription<msgs::UInt32>,
}

/// One cloud for the publisher thread.
struct CloudJob {
    snap: Snapshot,
    stamp: SystemTime,
    frame_id: String,
    fields: CloudFields,
}

/// Domain id from `ROS_DOMAIN_ID` (0 when unset), as rclcpp reads it.
fn domain_id() -> Result<u16, NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Ok(s) if !s.trim().is_empty() => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| NodeError::Setting(format!("ROS_DOMAIN_ID '{s}' must be an integer 0..=232"))),
        _ => Ok(0),
    }
}

/// Whether discovery stays on this host: `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (or `OFF`),
/// or the older `ROS_LOCALHOST_ONLY=1`.
fn localhost_only() -> bool {
    let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default().to_uppercase();
    range == "LOCALHOST" || range == "OFF" || std::env::var("ROS_LOCALHOST_ONLY").map(|v| v == "1").unwrap_or(false)
}

fn ros_err(e: impl std::fmt::Debug) -> NodeError {
    NodeError::Ros(format!("{e:?}"))
}

/// Topic names of this node: `<namespace>/<sub>/<base>` after the `--ros-args` remappings
/// (ros2-client joins a relative name to the root namespace with a double slash, so names are
/// resolved here).
struct Names<'a> {
    namespace: &'a str,
    node: &'a str,
    ros: &'a RosArgs,
}

impl Names<'_> {
    fn topic(&self, sub: &str, base: &str) -> Result<Name, NodeError> {
        let rel = if sub.is_empty() { base.to_string() } else { format!("{sub}/{base}") };
        let full = self.ros.remap_topic(self.namespace, self.node, &ros_args::resolve(self.namespace, self.node, &rel));
        let (ns, base) = full.rsplit_once('/').unwrap_or(("", &full));
        Name::new(if ns.is_empty() { "/" } else { ns }, base).map_err(ros_err)
    }

    fn sub<M: Typed + 'static>(&self, node: &mut Node, sub: &str, base: &str, qos: &QosProfile) -> Result<Subscription<M>, NodeError> {
        let topic = node.create_topic(&self.topic(sub, base)?, M::type_name(), qos).map_err(ros_err)?;
        node.create_subscription::<M>(&topic, Some(qos.clone())).map_err(ros_err)
    }

    fn publisher<M: Typed>(&self, node: &mut Node, base: &str, qos: &QosProfile) -> Result<Publisher<M>, NodeError> {
        let topic = node.create_topic(&self.topic("", base)?, M::type_name(), qos).map_err(ros_err)?;
        node.create_publisher(&topic, Some(qos.clone())).map_err(ros_err)
    }
}

/// Folds `--ros-args` into the settings: `__ns`/`__node`, and each `-p` into the command-line
/// setting or `--set` it stands for, so it passes the same checks.
fn apply_ros_args(mut args: RunArgs) -> Result<(RunArgs, Option<u32>), NodeError> {
    use ros2_client::ParameterValue as V;
    let ros = args.ros.clone();
    if let Some(ns) = ros.namespace {
        args.namespace = ns;
    }
    if let Some(n) = ros.node_name {
        args.node_name = n;
    }
    let mut ball_radius = None;
    for (name, v) in &ros.params {
        let bad = |why: String| NodeError::Setting(format!("--ros-args -p {name}: {why}"));
        if name == rp::QOS {
            // Read-only once the node runs, so not a parameter update: the start setting.
            match v {
                V::String(s) => args.qos = s.clone(),
                _ => return Err(bad("expected a string".into())),
            }
            continue;
        }
        // The parameter services' parser; the settings then pass the command-line checks.
        match ParamUpdate::try_from((name.as_str(), v)).map_err(bad)? {
            ParamUpdate::Model(n, ParamValue::Scalar(x)) => args.scene.set.push(format!("{n}={x}")),
            ParamUpdate::Model(n, ParamValue::Vec3([x, y, z])) => args.scene.set.push(format!("{n}={x},{y},{z}")),
            ParamUpdate::PublishRate(x) => args.publish_rate = x,
            ParamUpdate::RealtimeFactor(x) => args.realtime_factor = x,
            ParamUpdate::ImageRate(x) => args.image_rate = x,
            ParamUpdate::FrameId(f) => args.frame_id = f,
            ParamUpdate::Fields(f) => args.fields = f.to_string(),
            ParamUpdate::BallRadius(r) => ball_radius = Some(r),
        }
    }
    Ok((args, ball_radius))
}

/// Runs the node until SIGINT/SIGTERM (or `--duration`).
pub fn run(args: RunArgs) -> Result<(), NodeError> {
    let (args, ball_radius) = apply_ros_args(args)?;
    let scene = args.scene.resolve()?;
    let qos_choice: CloudQos = args.qos.parse().map_err(NodeError::Setting)?;
    // The command-line settings pass the same checks as the ROS parameters they become.
    for (name, v) in [(rp::PUBLISH_RATE, args.publish_rate), (rp::REALTIME_FACTOR, args.realtime_factor), (rp::IMAGE_RATE, args.image_rate)]
    {
        ParamUpdate::try_from((name, &ros2_client::ParameterValue::Double(v))).map_err(NodeError::Setting)?;
    }
    rp::check_frame_id(&args.frame_id).map_err(NodeError::Setting)?;
    let settings = Settings {
        publish_rate: args.publish_rate,
        realtime_factor: args.realtime_factor,
        frame_id: args.frame_id.clone(),
        fields: args.fields.parse().map_err(|e| NodeError::Setting(format!("fields: {e}")))?,
        ball_radius: ball_radius.unwrap_or(10),
        image_rate: args.image_rate,
    };
    let (camera, color_by_speed) = args.camera.camera(&scene.params)?;

    // Termination flag first, so a signal during set-up is not lost.
    let term = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, term.clone()).map_err(|e| NodeError::Ros(e.to_string()))?;
    }

    let engine = open_engine(&scene.engine)?;
    let sim = Simulation::new(engine, scene.params, scene.particles, scene.grid, scene.seed)?;

    // DDS participant.
    let mut dpb = DomainParticipantBuilder::new(domain_id()?);
    if localhost_only() {
        dpb = dpb.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let ctx = Context::from_domain_participant(dpb.build().map_err(ros_err)?).map_err(ros_err)?;

    // Parameters: the model's (one source of truth: `accepted`) and the node settings.
    let accepted = Arc::new(Mutex::new(*sim.params()));
    let (param_tx, param_rx) = mpsc::channel::<ParamUpdate>();
    // The parameter services are ours (param_services.rs), for descriptions and ranges.
    let mut opts = NodeOptions::new().enable_rosout(true).start_parameter_services(false);
    for spec in PARAMS {
        let v = sim.params().get(spec.name).map_err(crate::error::SimError::from)?;
        opts = opts.declare_parameter(spec.name, rp::ros_value(v));
    }
    use ros2_client::ParameterValue as V;
    opts = opts
        .declare_parameter(rp::PUBLISH_RATE, V::Double(settings.publish_rate))
        .declare_parameter(rp::REALTIME_FACTOR, V::Double(settings.realtime_factor))
        .declare_parameter(rp::QOS, V::String(args.qos.clone()))
        .declare_parameter(rp::FRAME_ID, V::String(settings.frame_id.clone()))
        .declare_parameter(rp::FIELDS, V::String(settings.fields.to_string()))
        .declare_parameter(rp::BALL_RADIUS, V::Integer(settings.ball_radius as i64))
        .declare_parameter(rp::IMAGE_RATE, V::Double(settings.image_rate));
    let acc_v = accepted.clone();
    let acc_s = accepted.clone();
    let qos_at_start = args.qos.clone();
    opts = opts
        .parameter_validator(Box::new(move |n, v| {
            // Declaring a parameter with its start value passes through here too.
            if n == rp::QOS && matches!(v, V::String(s) if *s == qos_at_start) {
                return Ok(());
            }
            rp::validate(&acc_v, n, v).map(|_| ())
        }))
        .parameter_set_action(Box::new(move |n, v| {
            if n == rp::QOS {
                return Ok(());
            }
            let u = ParamUpdate::try_from((n, v))?;
            rp::accept(&acc_s, &u)?;
            param_tx.send(u).map_err(|_| "node is shutting down".to_string())
        }));
    let mut node = ctx.new_node(NodeName::new(&args.namespace, &args.node_name).map_err(ros_err)?, opts).map_err(ros_err)?;

    // Topics. Names are relative to the node's namespace, then remapped.
    let names = Names { namespace: &args.namespace, node: &args.node_name, ros: &args.ros };
    let cloud_qos = match qos_choice {
        CloudQos::Sensor => QosProfile::subscription_default().durability(Durability::Volatile).history(History::KeepLast { depth: 5 }),
        CloudQos::Reliable => QosProfile::publisher_default()
            .reliability_reliable(WhenFull::Fail)
            .durability(Durability::Volatile)
            .history(History::KeepLast { depth: 10 }),
    };
    let reliable = QosProfile::publisher_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(10)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let cloud_pub: Publisher<msgs::PointCloud2> = names.publisher(&mut node, "particles", &cloud_qos)?;
    let stats_pub: Publisher<msgs::SimStats> = names.publisher(&mut node, "stats", &reliable)?;
    let image_pub: Publisher<msgs::Image> = names.publisher(&mut node, "image", &cloud_qos)?;
    let info_pub: Publisher<msgs::CameraInfo> = names.publisher(&mut node, "camera_info", &cloud_qos)?;
    let mut scalars = Vec::new();
    let mut vectors = Vec::new();
    for spec in PARAMS {
        match spec.kind {
            ParamKind::Scalar => scalars.push((spec.name, names.sub(&mut node, "params", spec.name, &reliable)?)),
            ParamKind::Vec3 => vectors.push((spec.name, names.sub(&mut node, "params", spec.name, &reliable)?)),
        }
    }
    let subs = Subs {
        pose: names.sub(&mut node, "collider", "pose", &reliable)?,
        scalars,
        vectors,
        all: names.sub(&mut node, "", "params", &reliable)?,
        reset: names.sub(&mut node, "", "reset", &reliable)?,
        drop_ball: names.sub(&mut node, "", "drop_ball", &reliable)?,
        count: names.sub(&mut node, "", "particle_count", &reliable)?,
    };

    let param_services = super::param_services::ParamServices::new(&mut node)?;

    // Spinner (discovery, parameter events) on its own thread.
    let spinner = node.spinner().map_err(ros_err)?;
    std::thread::Builder::new()
        .name("ros-spinner".into())
        .spawn(move || {
            if let Err(e) = smol::block_on(spinner.spin()) {
                error!("ROS spinner stopped: {e:?}");
            }
        })
        .map_err(|e| NodeError::Ros(e.to_string()))?;

    // Publisher thread: encodes and writes clouds; one job in flight, newer frames win.
    let (cloud_tx, cloud_rx) = mpsc::sync_channel::<CloudJob>(1);
    let published = Arc::new(std::sync::atomic::AtomicU64::new(0));
    let pub_count = published.clone();
    let publisher = std::thread::Builder::new()
        .name("cloud-publisher".into())
        .spawn(move || publish_clouds(cloud_rx, cloud_pub, pub_count))
        .map_err(|e| NodeError::Ros(e.to_string()))?;

    let fq = node.fully_qualified_name();
    let topic_ns = if args.namespace == "/" { String::new() } else { args.namespace.trim_end_matches('/').to_string() };
    let status = format!(
        "{fq}: {} particles on {}; publishing {topic_ns}/particles (PointCloud2, {:?} QoS, {} Hz, frame '{}') and {topic_ns}/stats; \
         subscribed to {topic_ns}/collider/pose, {topic_ns}/params[/<name>], {topic_ns}/reset, {topic_ns}/drop_ball, {topic_ns}/particle_count",
        sim.len(),
        sim.backend_name(),
        qos_choice,
        settings.publish_rate,
        settings.frame_id
    );
    info!("{status}");
    rosout!(node, ros2::LogLevel::Info, "{}", status);

    let mut lp = Loop {
        sim,
        node,
        subs,
        settings,
        accepted,
        param_rx,
        cloud_tx,
        stats_pub,
        param_services,
        image: ImageOut { publisher: image_pub, info: info_pub, camera, color_by_speed, pending: None },
        published,
        pending: VecDeque::new(),
        last_pose: None,
        last_stats: None,
    };
    let result = lp.run(&term, args.duration);
    let Loop { node, cloud_tx, .. } = lp;
    drop(cloud_tx);
    // A write of a large cloud can take long; wait for it at most 1 s, then leave it (the process
    // ends with the thread).
    let t0 = Instant::now();
    while !publisher.is_finished() && t0.elapsed() < Duration::from_secs(1) {
        std::thread::sleep(Duration::from_millis(5));
    }
    if publisher.is_finished() {
        let _ = publisher.join();
    } else {
        warn!("cloud publisher still writing at exit; not waiting for it");
    }
    drop(node); // stops the spinner (once; a second stop request would find it gone)
    info!("{fq}: shut down");
    result
}

fn publish_clouds(rx: Receiver<CloudJob>, publisher: Publisher<msgs::PointCloud2>, count: Arc<std::sync::atomic::AtomicU64>) {
    while let Ok(job) = rx.recv() {
        let p = &job.snap.particles;
        match pointcloud::encode(&p.pos, &p.vel, job.fields) {
            Ok(c) => {
                let msg = msgs::PointCloud2 {
                    header: msgs::Header { stamp: msgs::Time::from_system(job.stamp), frame_id: job.frame_id },
                    height: 1,
                    width: c.width,
                    fields: c
                        .fields
                        .iter()
                        .map(|f| msgs::PointField { name: f.name.to_string(), offset: f.offset, datatype: f.datatype, count: f.count })
                        .collect(),
                    is_bigendian: false,
                    point_step: c.point_step,
                    row_step: c.row_step,
                    data: c.data,
                    is_dense: true,
                };
                match publisher.publish(msg) {
                    Ok(()) => {
                        count.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) => log::debug!("cloud not written: {e:?}"),
                }
            }
            Err(e) => error!("{e}"),
        }
    }
}

/// The camera topics.
struct ImageOut {
    publisher: Publisher<msgs::Image>,
    info: Publisher<msgs::CameraInfo>,
    camera: crate::render::Camera,
    color_by_speed: bool,
    /// A frame on its way back from the GPU, with its stamp.
    pending: Option<(crate::render::PendingFrame, msgs::Time)>,
}

impl ImageOut {
    /// Frame of the image (an optical frame: x right, y down, z forward).
    const FRAME: &'static str = "particle_sim_camera";

    fn camera_info(&self, stamp: msgs::Time) -> msgs::CameraInfo {
        let c = &self.camera;
        let (fx, fy, cx, cy) = c.intrinsics();
        msgs::CameraInfo {
            header: msgs::Header { stamp, frame_id: Self::FRAME.into() },
            height: c.height,
            width: c.width,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
            binning_x: 0,
            binning_y: 0,
            roi: msgs::RegionOfInterest::default(),
        }
    }
}

struct PoseState {
    center: Vec3,
    sim_time: f64,
    wall: Instant,
}

struct Loop {
    sim: Simulation,
    node: Node,
    subs: Subs,
    settings: Settings,
    accepted: Arc<Mutex<SimParams>>,
    param_rx: Receiver<ParamUpdate>,
    cloud_tx: SyncSender<CloudJob>,
    stats_pub: Publisher<msgs::SimStats>,
    param_services: super::param_services::ParamServices,
    image: ImageOut,
    published: Arc<std::sync::atomic::AtomicU64>,
    /// (step, wall-clock time) of requested snapshots.
    pending: VecDeque<(u64, SystemTime)>,
    last_pose: Option<PoseState>,
    last_stats: Option<(Stats, u32)>,
}

impl Loop {
    fn warn(&self, msg: String) {
        warn!("{msg}");
        rosout!(self.node, ros2::LogLevel::Warn, "{}", msg);
    }

    fn run(&mut self, term: &AtomicBool, duration: f64) -> Result<(), NodeError> {
        let start = Instant::now();
        // Pacing reference: simulated time `ref_sim` at wall time `ref_wall`.
        let (mut ref_wall, mut ref_sim) = (Instant::now(), self.sim.sim_time());
        let mut chunk: u64 = 1; // steps per loop turn, from the measured rate
        let mut next_pub = Instant::now();
        let mut next_stats = Instant::now() + Duration::from_secs_f64(1.0 / STATS_RATE);
        let mut next_image = Instant::now();
        let (mut window_start, mut window_steps, mut window_sim, mut window_pub) =
            (Instant::now(), self.sim.step_count(), self.sim.sim_time(), 0u64);
        let mut last_rtf = self.settings.realtime_factor;
        while !term.load(Ordering::Relaxed) {
            if duration > 0.0 && start.elapsed().as_secs_f64() >= duration {
                break;
            }
            self.drain_inputs();
            if self.settings.realtime_factor != last_rtf {
                (ref_wall, ref_sim, last_rtf) = (Instant::now(), self.sim.sim_time(), self.settings.realtime_factor);
            }
            // Steps due by the realtime factor; a backlog of over 0.25 s is dropped (the sim
            // runs as fast as it can then, and stats say so).
            let dt = self.sim.params().dt as f64;
            let target = ref_sim + ref_wall.elapsed().as_secs_f64() * self.settings.realtime_factor;
            let mut due = ((target - self.sim.sim_time()) / dt).floor().max(0.0) as u64;
            if (due as f64) * dt > 0.25 * self.settings.realtime_factor.max(1e-3) {
                (ref_wall, ref_sim) = (Instant::now(), self.sim.sim_time());
                due = chunk;
            }
            if due > 0 {
                let n = due.min(chunk).min(u32::MAX as u64);
                if let Err(e) = self.sim.step(n as u32) {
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
                let period = Duration::from_secs_f64(1.0 / self.settings.publish_rate);
                next_pub += period;
                if next_pub < now {
                    next_pub = now + period;
                }
            }
            self.poll_image();
            if self.settings.image_rate > 0.0 && now >= next_image {
                self.request_image();
                let period = Duration::from_secs_f64(1.0 / self.settings.image_rate);
                next_image = (next_image + period).max(now);
            }
            match self.sim.poll_snapshot() {
                Ok(Some(s)) => self.on_snapshot(s),
                Ok(None) => {}
                Err(e) => error!("readback: {e}"),
            }
            if now >= next_stats {
                let secs = window_start.elapsed().as_secs_f64().max(1e-9);
                let pubs = self.published.load(Ordering::Relaxed);
                let sps = (self.sim.step_count() - window_steps) as f64 / secs;
                let rtf = (self.sim.sim_time() - window_sim) / secs;
                let rate = (pubs - window_pub) as f64 / secs;
                log::debug!("stats: {sps:.1} steps/s, {rate:.1} clouds/s, realtime factor {rtf:.3}");
                self.publish_stats(sps, rate, rtf);
                // Steps per loop turn: about 4 ms of the measured step rate, so inputs, publishing
                // and signals are served every few ms. (GPU steps are queued, not waited for, so
                // the time of one `step` call does not measure them; the rate over a window does.)
                chunk = ((sps * 0.004) as u64).clamp(1, 1 << 16);
                (window_start, window_steps, window_sim, window_pub) = (Instant::now(), self.sim.step_count(), self.sim.sim_time(), pubs);
                next_stats = now + Duration::from_secs_f64(1.0 / STATS_RATE);
            }
            if let Some(p) = &self.last_pose {
                if p.wall.elapsed() > POSE_TIMEOUT && self.sim.collider_velocity() != Vec3::ZERO {
                    let c = self.sim.params().collider_center;
                    let _ = self.sim.set_collider(c, Vec3::ZERO);
                }
            }
            // Sleep until the next step is due (or 1 ms), unless work is waiting.
            let ahead = self.sim.sim_time() - (ref_sim + ref_wall.elapsed().as_secs_f64() * self.settings.realtime_factor);
            if ahead > 0.0 {
                let wait = (ahead / self.settings.realtime_factor).min(0.002);
                std::thread::sleep(Duration::from_secs_f64(wait.max(0.0002)));
            }
        }
        Ok(())
    }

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
        let job = CloudJob { snap: s, stamp, frame_id: self.settings.frame_id.clone(), fields: self.settings.fields };
        match self.cloud_tx.try_send(job) {
            Ok(()) | Err(TrySendError::Full(_)) => {}
            Err(TrySendError::Disconnected(_)) => error!("cloud publisher stopped"),
        }
    }

    /// Submits a frame of the GPU state (unless one is still on its way).
    fn request_image(&mut self) {
        if self.image.pending.is_some() {
            return;
        }
        let stamp = msgs::Time::from_system(SystemTime::now());
        match self.sim.render_submit(&self.image.camera, self.image.color_by_speed) {
            Ok(p) => self.image.pending = Some((p, stamp)),
            Err(e) => self.image_failed(e),
        }
    }

    /// Publishes `image` + `camera_info` (same stamp) when the submitted frame has come back.
    fn poll_image(&mut self) {
        let Some((pending, stamp)) = &self.image.pending else { return };
        let stamp = *stamp;
        match pending.poll() {
            Ok(None) => {}
            Ok(Some(f)) => {
                self.image.pending = None;
                let msg = msgs::Image {
                    header: msgs::Header { stamp, frame_id: ImageOut::FRAME.into() },
                    height: f.height,
                    width: f.width,
                    encoding: "rgb8".into(),
                    is_bigendian: 0,
                    step: 3 * f.width,
                    data: f.rgb,
                };
                if let Err(e) = self.image.publisher.publish(msg) {
                    log::debug!("image not written: {e:?}");
                }
                let _ = self.image.info.publish(self.image.camera_info(stamp));
            }
            Err(e) => {
                self.image.pending = None;
                self.image_failed(e);
            }
        }
    }

    fn image_failed(&mut self, e: crate::error::SimError) {
        self.warn(format!("image not rendered ({e}); image_rate set to 0"));
        self.settings.image_rate = 0.0;
        let _ = self.node.set_parameter(rp::IMAGE_RATE, ros2_client::ParameterValue::Double(0.0));
    }

    fn publish_stats(&mut self, sps: f64, rate: f64, rtf: f64) {
        let (st, overflow) = self.last_stats.unwrap_or((
            Stats { com: Vec3::ZERO, min: Vec3::ZERO, max: Vec3::ZERO, ke_per_particle: 0.0, max_speed: 0.0, finite: true },
            0,
        ));
        let msg = msgs::SimStats {
            stamp: msgs::Time::from_system(SystemTime::now()),
            step: self.sim.step_count(),
            sim_time: self.sim.sim_time(),
            particle_count: self.sim.len(),
            steps_per_second: sps,
            publish_rate: rate,
            realtime_factor: rtf,
            kinetic_energy: st.ke_per_particle,
            max_speed: st.max_speed as f64,
            grid_overflow: overflow,
            backend: self.sim.backend_name(),
        };
        if let Err(e) = self.stats_pub.publish(msg) {
            log::debug!("stats not written: {e:?}");
        }
    }

    /// Applies everything that arrived: parameter requests and changes first, then topics.
    fn drain_inputs(&mut self) {
        self.param_services.serve(&self.node, &self.accepted);
        while let Ok(u) = self.param_rx.try_recv() {
            self.apply(u);
        }
        while let Ok(Some((m, _))) = self.subs.pose.take() {
            self.on_pose(m);
        }
        let mut sets: Vec<(&'static str, ros2_client::ParameterValue)> = Vec::new();
        for (name, s) in &self.subs.scalars {
            while let Ok(Some((m, _))) = s.take() {
                sets.push((name, ros2_client::ParameterValue::Double(m.data as f64)));
            }
        }
        for (name, s) in &self.subs.vectors {
            while let Ok(Some((m, _))) = s.take() {
                sets.push((name, ros2_client::ParameterValue::DoubleArray(m.to_array().to_vec())));
            }
        }
        for (name, v) in sets {
            // Through the node's parameter store: validator, then the set action, then `apply`.
            if let Err(e) = self.node.set_parameter(name, v) {
                self.warn(format!("params/{name} rejected: {e}"));
            }
        }
        while let Ok(Some((m, _))) = self.subs.all.take() {
            self.on_all_params(m);
        }
        while let Ok(Some((m, _))) = self.subs.reset.take() {
            match m.data.parse::<ResetKind>() {
                Ok(k) => match self.sim.reset(k) {
                    Ok(()) => info!("reset {k:?}"),
                    Err(e) => self.warn(format!("reset rejected: {e}")),
                },
                Err(e) => self.warn(format!("reset rejected: {e}")),
            }
        }
        while let Ok(Some((m, _))) = self.subs.drop_ball.take() {
            let c = [m.x as f32, m.y as f32, m.z as f32];
            match self.sim.drop_ball(c, self.settings.ball_radius) {
                Ok(k) => info!("dropped a ball of {k} particles"),
                Err(e) => self.warn(format!("drop_ball rejected: {e}")),
            }
        }
        while let Ok(Some((m, _))) = self.subs.count.take() {
            match self.sim.set_particle_count(m.data) {
                Ok(()) => {
                    self.pending.clear();
                    info!("particle count now {}", m.data);
                }
                Err(e) => self.warn(format!("particle_count rejected: {e}")),
            }
        }
        // Parameter changes made above reach `param_rx` through the set action.
        while let Ok(u) = self.param_rx.try_recv() {
            self.apply(u);
        }
    }

    fn apply(&mut self, u: ParamUpdate) {
        match u {
            ParamUpdate::Model(name, v) => {
                let r = if name == "collider_center" {
                    match v {
                        ParamValue::Vec3(c) => {
                            self.sim.set_collider(Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32), self.sim.collider_velocity())
                        }
                        ParamValue::Scalar(_) => Ok(()),
                    }
                } else {
                    self.sim.set_param(name, v)
                };
                if let Err(e) = r {
                    // Accepted by the store but refused by the engine (e.g. a grid beyond the
                    // device's limits): put the store back to what runs.
                    self.warn(format!("{name} rejected by the simulation: {e}"));
                    let current = *self.sim.params();
                    if let Ok(mut a) = self.accepted.lock() {
                        *a = current;
                    }
                    if let Ok(v) = current.get(name) {
                        let _ = self.node.set_parameter(name, rp::ros_value(v));
                    }
                }
            }
            ParamUpdate::PublishRate(r) => self.settings.publish_rate = r,
            ParamUpdate::RealtimeFactor(r) => self.settings.realtime_factor = r,
            ParamUpdate::FrameId(f) => self.settings.frame_id = f,
            ParamUpdate::Fields(f) => self.settings.fields = f,
            ParamUpdate::BallRadius(b) => self.settings.ball_radius = b,
            ParamUpdate::ImageRate(r) => self.settings.image_rate = r,
        }
    }

    fn on_pose(&mut self, m: msgs::Pose) {
        let p = m.position;
        let c = Vec3::new(p.x as f32, p.y as f32, p.z as f32);
        if !c.is_finite() || ![p.x, p.y, p.z].iter().all(|v| v.is_finite()) {
            self.warn("collider/pose rejected: position must be finite".into());
            return;
        }
        let now_sim = self.sim.sim_time();
        let mut v = self.sim.collider_velocity();
        if let Some(last) = &self.last_pose {
            let dts = now_sim - last.sim_time;
            if dts > 0.0 {
                v = (c - last.center) / dts as f32;
            }
        }
        // Bound the collider's speed: half a particle radius per step, so it cannot tunnel.
        let vmax = 0.5 * self.sim.params().particle_radius / self.sim.params().dt;
        if v.length() > vmax {
            v = v.normalize() * vmax;
        }
        let prev = self.sim.params().collider_center;
        match self.sim.set_collider(c, v) {
            Ok(()) => {
                if let Ok(mut a) = self.accepted.lock() {
                    a.collider_center = c;
                }
                let _ = self.node.set_parameter("collider_center", rp::ros_value(ParamValue::Vec3([c.x as f64, c.y as f64, c.z as f64])));
                self.last_pose = Some(PoseState { center: c, sim_time: now_sim, wall: Instant::now() });
            }
            Err(e) => {
                let _ = self.sim.set_collider(prev, Vec3::ZERO);
                self.warn(format!("collider/pose rejected: {e}"));
            }
        }
    }

    fn on_all_params(&mut self, m: msgs::SimParams) {
        let mut next = *self.sim.params();
        if let Err(e) = next.set_many(&m.values()) {
            self.warn(format!("params rejected: {e}"));
            return;
        }
        if let Err(e) = self.sim.set_params(next) {
            self.warn(format!("params rejected: {e}"));
            return;
        }
        if let Ok(mut a) = self.accepted.lock() {
            *a = next;
        }
        for spec in PARAMS {
            if let Ok(v) = next.get(spec.name) {
                if let Err(e) = self.node.set_parameter(spec.name, rp::ros_value(v)) {
                    error!("parameter store out of step for {}: {e}", spec.name);
                }
            }
        }
        info!("params applied");
    }
}
