/*!
What the node publishes: the cloud (packed by the engine into the message's own buffer, header
and stamp included, then written on a thread of its own, so a slow DDS write never delays the
stepping; one in flight, newer clouds win), the camera topics
(`image` + `camera_info` with one stamp), and the stats message.
*/

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use log::{error, warn};
use ros2_client::Publisher;

use crate::pointcloud::{CloudFields, CloudRequest, PackedCloud};
use crate::render::{Camera, PendingFrame};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire;
use crate::ros::NodeError;
use crate::sim::Simulation;
use crate::stats::Stats;

/// Message buffers DDS has let go of (a cloud dropped from its history), for the next clouds:
/// packing 1 M points into a fresh buffer takes three to four times as long here as into a
/// reused one (`bench/results/ros/cloud_cost_written_once.txt`): the page faults cost more than
/// the packing. At most two wait; the rest are freed.
#[derive(Clone, Default)]
pub struct Buffers(Arc<Mutex<Vec<Vec<u8>>>>);

/// Buffers kept for reuse at most (each the size of a cloud).
const POOLED: usize = 2;

impl Buffers {
    /// A buffer given back, or an empty one.
    pub fn take(&self) -> Vec<u8> {
        self.0.lock().ok().and_then(|mut v| v.pop()).unwrap_or_default()
    }

    /// `buffer` as the bytes of a message, back here when DDS drops them.
    fn lend(&self, buffer: Vec<u8>) -> bytes::Bytes {
        bytes::Bytes::from_owner(Lent { buffer, home: self.clone() })
    }
}

/// A message's buffer while DDS holds it.
struct Lent {
    buffer: Vec<u8>,
    home: Buffers,
}

impl AsRef<[u8]> for Lent {
    fn as_ref(&self) -> &[u8] {
        &self.buffer
    }
}

impl Drop for Lent {
    fn drop(&mut self) {
        if let Ok(mut free) = self.home.0.lock() {
            if free.len() < POOLED {
                free.push(std::mem::take(&mut self.buffer));
            }
        }
    }
}

/// The cloud publisher thread and its queue.
pub struct Clouds {
    /// Buffers for the next clouds' messages.
    pub buffers: Buffers,
    tx: Option<SyncSender<PackedCloud>>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// Clouds written so far.
    pub published: Arc<AtomicU64>,
    /// Points in the last cloud written.
    pub points: Arc<AtomicU64>,
    /// The writer (shared with the thread), for its matched subscriber count.
    publisher: Arc<Publisher<wire::PointCloud2>>,
    /// The last cloud was refused (said once until one is published again).
    refused: bool,
}

impl Clouds {
    /// Starts the thread that writes to `publisher`.
    pub fn start(publisher: Publisher<wire::PointCloud2>) -> Result<Self, NodeError> {
        let (tx, rx) = mpsc::sync_channel::<PackedCloud>(1);
        let buffers = Buffers::default();
        let home = buffers.clone();
        let published = Arc::new(AtomicU64::new(0));
        let points = Arc::new(AtomicU64::new(0));
        let (count, width) = (published.clone(), points.clone());
        let publisher = Arc::new(publisher);
        let writer = publisher.clone();
        let thread = std::thread::Builder::new()
            .name("cloud-publisher".into())
            .spawn(move || write_clouds(rx, &writer, &home, count, width))
            .map_err(|e| NodeError::Ros(e.to_string()))?;
        Ok(Self { buffers, tx: Some(tx), thread: Some(thread), published, points, publisher, refused: false })
    }

    /// Subscribers matched to the cloud now (`node` made the publisher).
    pub fn subscribers(&self, node: &ros2_client::Node) -> usize {
        self.publisher.get_subscription_count(node)
    }

    /// What to ask the engine for: the cloud of `sim` now with `fields`, at most `max_points`,
    /// framed as a PointCloud2 stamped `stamp` in `frame_id` (the header is written now, so the
    /// stamp travels inside the message with its data), into `buffer`.
    pub fn request(
        sim: &Simulation,
        stamp: wire::Time,
        frame_id: &str,
        (fields, max_points): (CloudFields, usize),
        buffer: Vec<u8>,
    ) -> Result<CloudRequest, String> {
        let width = crate::pointcloud::width(sim.len() as usize, max_points);
        let (head, tail) = wire::PointCloud2::framing(wire::Header { stamp, frame_id: frame_id.to_string() }, fields, width)?;
        Ok(CloudRequest { fields, max_points, head, tail, buffer })
    }

    /// Asks `sim` for the cloud of its state now, stamped `stamp`, with the settings' frame,
    /// fields and cap, into a buffer DDS gave back.
    pub fn ask(&mut self, sim: &mut Simulation, stamp: wire::Time, s: &NodeSettings) {
        let asked = Self::request(sim, stamp, &s.frame_id, (s.fields, s.cloud_max_points as usize), self.buffers.take())
            .and_then(|r| sim.request_cloud(r).map_err(|e| e.to_string()));
        if let Err(e) = asked {
            self.failed(e);
        }
    }

    /// Hands a cloud `sim` has finished to the writer thread.
    pub fn collect(&mut self, sim: &mut Simulation) {
        match sim.poll_cloud() {
            Ok(Some(c)) => {
                self.refused = false;
                self.send(c);
            }
            Ok(None) => {}
            Err(e) => self.failed(e.to_string()),
        }
    }

    /// A cloud not published, said once until one is again (a diverged state refuses every
    /// cloud: the error is not repeated 30 times a second).
    fn failed(&mut self, e: String) {
        if !std::mem::replace(&mut self.refused, true) {
            error!("{e} (unstable parameters?)");
        }
    }

    /// Queues a packed cloud (a whole PointCloud2 body, from [`Self::request`]) unless one is
    /// waiting already (the newer one is dropped then: the writer is behind). Never blocks.
    fn send(&self, cloud: PackedCloud) {
        let Some(tx) = &self.tx else { return };
        match tx.try_send(cloud) {
            Ok(()) | Err(TrySendError::Full(_)) => {}
            Err(TrySendError::Disconnected(_)) => error!("cloud publisher stopped"),
        }
    }

    /// Ends the thread, waiting at most 1 s for a write in progress (a large cloud can take
    /// long; the process ends with the thread then).
    pub fn stop(&mut self) {
        self.tx = None;
        let Some(thread) = self.thread.take() else { return };
        let t0 = Instant::now();
        while !thread.is_finished() && t0.elapsed() < Duration::from_secs(1) {
            std::thread::sleep(Duration::from_millis(5));
        }
        if thread.is_finished() {
            let _ = thread.join();
        } else {
            warn!("cloud publisher still writing at exit; not waiting for it");
        }
    }
}

/// Writes each packed cloud as it is: its buffer is the message's CDR body, handed to DDS
/// without a copy (and back to `buffers` when DDS lets go of it).
fn write_clouds(
    rx: Receiver<PackedCloud>,
    publisher: &Publisher<wire::PointCloud2>,
    buffers: &Buffers,
    count: Arc<AtomicU64>,
    width: Arc<AtomicU64>,
) {
    while let Ok(cloud) = rx.recv() {
        let points = cloud.width;
        match publisher.publish_serialized(buffers.lend(cloud.buffer)) {
            Ok(()) => {
                count.fetch_add(1, Ordering::Relaxed);
                width.store(points as u64, Ordering::Relaxed);
            }
            Err(e) => log::debug!("cloud not written: {e:?}"),
        }
    }
}

/// The camera's topics: colour and depth images with their camera_info, all of one frame and
/// stamp (and the colour's aliases `image` and `camera_info`).
pub struct CameraTopics {
    color: [Publisher<wire::Image>; 2],
    color_info: [Publisher<wire::CameraInfo>; 2],
    depth: Publisher<wire::Image>,
    depth_info: Publisher<wire::CameraInfo>,
    points: Publisher<wire::PointCloud2>,
    /// Whether the next frame also goes out as `depth/points`.
    pub points_due: bool,
    /// Since when `camera_frame` has not been on TF, and whether that was said.
    lost: Option<(Instant, bool)>,
    /// The fixed camera (its pose when `camera_frame` is empty; its size and field of view always).
    camera: Camera,
    color_by_speed: bool,
    /// A frame on its way back from the GPU, with its stamp, frame id, camera and whether it
    /// goes out as `depth/points` too.
    pending: Option<(PendingFrame, wire::Time, String, Camera, bool)>,
}

/// The camera's publishers: `color/image`, `image`, `color/camera_info`, `camera_info`,
/// `depth/image`, `depth/camera_info`.
pub struct CameraPublishers {
    /// `color/image` and its alias `image`.
    pub color: [Publisher<wire::Image>; 2],
    /// `color/camera_info` and its alias `camera_info`.
    pub color_info: [Publisher<wire::CameraInfo>; 2],
    /// `depth/image`.
    pub depth: Publisher<wire::Image>,
    /// `depth/camera_info`.
    pub depth_info: Publisher<wire::CameraInfo>,
    /// `depth/points`.
    pub points: Publisher<wire::PointCloud2>,
}

impl CameraTopics {
    /// Frame of the fixed camera (an optical frame: x right, y down, z forward).
    pub const FRAME: &'static str = "particle_sim_camera";

    /// The topics for this camera.
    pub fn new(p: CameraPublishers, camera: Camera, color_by_speed: bool) -> Self {
        Self {
            color: p.color,
            color_info: p.color_info,
            depth: p.depth,
            depth_info: p.depth_info,
            points: p.points,
            points_due: false,
            lost: None,
            camera,
            color_by_speed,
            pending: None,
        }
    }

    /// The fixed camera's frame in `parent` (for `/tf_static`).
    pub fn transform(&self, parent: &str, stamp: wire::Time) -> crate::ros::wire::TransformStamped {
        crate::ros::outputs::frames::camera_transform(&self.camera, parent, Self::FRAME, stamp)
    }

    /// The camera of a frame, `size` (width, height, vertical field of view in degrees): the
    /// fixed one, or the one whose optical frame is at `optical` (a pose in the cloud's frame).
    pub fn camera_at(&self, optical: Option<(glam::Vec3, glam::Quat)>, (width, height, fov): (u32, u32, f64)) -> Camera {
        let fixed = Camera { width, height, fov_y_deg: fov as f32, ..self.camera };
        optical.map_or(fixed, |(o, q)| fixed.from_optical(o, q))
    }

    /// Submits a frame through the camera on `frame` (`pose`: where TF puts it, or why not;
    /// `frame` empty: the fixed camera), `size` (width, height, field of view), stamped `stamp`.
    /// A frame TF cannot place gives no image, and a warning to say (once, after the grace a
    /// body on TF gets: the robot's TF comes a little after the node starts).
    pub fn request_at(
        &mut self,
        sim: &mut Simulation,
        stamp: wire::Time,
        frame: &str,
        size: (u32, u32, f64),
        pose: Result<Option<(glam::Vec3, glam::Quat)>, String>,
    ) -> Result<Option<String>, crate::error::SimError> {
        let pose = match pose {
            Ok(p) => {
                self.lost = None;
                p
            }
            Err(e) => {
                let since = *self.lost.get_or_insert((Instant::now(), false));
                if !since.1 && since.0.elapsed() >= crate::ros::inputs::colliders::FIRST_PLACED_WITHIN {
                    self.lost = Some((since.0, true));
                    return Ok(Some(format!("camera_frame {frame}: {e}; no images until it is on TF")));
                }
                return Ok(None);
            }
        };
        let frame_id = if frame.is_empty() { Self::FRAME } else { frame };
        self.request(sim, stamp, frame_id, self.camera_at(pose, size))?;
        Ok(None)
    }

    /// Submits a frame of the current state through `camera`, stamped `stamp`, in `frame_id`,
    /// unless one is still on its way.
    pub fn request(
        &mut self,
        sim: &mut Simulation,
        stamp: wire::Time,
        frame_id: &str,
        camera: Camera,
    ) -> Result<(), crate::error::SimError> {
        if self.pending.is_some() {
            return Ok(());
        }
        let p = sim.render_submit(&camera, self.color_by_speed)?;
        self.pending = Some((p, stamp, frame_id.to_string(), camera, std::mem::take(&mut self.points_due)));
        Ok(())
    }

    /// Publishes the images and their camera_info (one stamp and frame) when the submitted
    /// frame has come back.
    pub fn poll(&mut self) -> Result<(), crate::error::SimError> {
        let Some((pending, ..)) = &self.pending else { return Ok(()) };
        let frame = pending.poll();
        if matches!(frame, Ok(None)) {
            return Ok(());
        }
        let Some((_, stamp, frame_id, camera, points)) = self.pending.take() else { return Ok(()) };
        if let Some(f) = frame? {
            let header = wire::Header { stamp, frame_id };
            let info = wire::CameraInfo::of(header.clone(), &camera);
            // (A write error carries the whole message: counted, not printed.)
            let mut failed = 0;
            for (image, inf) in self.color.iter().zip(&self.color_info) {
                failed += image.publish(wire::Image::rgb8(header.clone(), &f)).is_err() as u32;
                failed += inf.publish(info.clone()).is_err() as u32;
            }
            failed += self.depth.publish(wire::Image::depth32(header.clone(), &f)).is_err() as u32;
            failed += self.depth_info.publish(info).is_err() as u32;
            if points {
                let cloud = wire::PointCloud2::organised_xyzrgb(header, f.width, f.height, f.registered_points(&camera));
                failed += self.points.publish(cloud).is_err() as u32;
            }
            if failed > 0 {
                log::debug!("{failed} camera messages not written");
            }
        }
        Ok(())
    }
}

/// What the node publishes and listens to, in one line, each topic as resolved (namespace,
/// then `--ros-args -r` remappings).
pub fn status_line(cfg: &crate::ros::start::node_config::NodeConfig, fq: &str, sim: &Simulation) -> String {
    let names = crate::ros::topics::Names { namespace: &cfg.namespace, node: &cfg.node_name, ros: &cfg.ros };
    let topic = |base: &str| names.topic("", base).map_or_else(|_| base.to_string(), |n| n.to_string());
    let s = &cfg.settings;
    let inputs: Vec<String> = ["collider/pose", "params", "reset", "drop_ball", "particle_count"].iter().map(|b| topic(b)).collect();
    format!(
        "{}: {} particles on {}; publishing {} (PointCloud2, {:?} QoS, {} Hz, frame '{}') and {}; subscribed to {}",
        fq,
        sim.len(),
        sim.backend_name(),
        topic("particles"),
        s.qos,
        s.publish_rate,
        s.frame_id,
        topic("stats"),
        inputs.join(", ")
    )
}

/// The periodic status line: rates over its window, the realtime factor achieved and asked, and
/// the run state when not playing.
pub fn status_report(r: &crate::ros::pacing::Rates, asked: f64, subscribers: usize, state: Option<&str>) -> String {
    let state = state.map(|s| format!(" ({s})")).unwrap_or_default();
    format!(
        "{:.1} steps/s, realtime factor {:.2} (asked {asked}), {:.1} clouds/s to {subscribers} subscriber{}{state}",
        r.steps_per_second,
        r.realtime_factor,
        r.clouds_per_second,
        if subscribers == 1 { "" } else { "s" }
    )
}

/// The stats message of the simulation now, with the window's rates and the last cloud's
/// statistics (and grid overflow).
pub fn stats_message(
    sim: &Simulation,
    stamp: wire::Time,
    rates: &crate::ros::pacing::Rates,
    last: Option<(Stats, u32)>,
    points: u32,
) -> wire::SimStats {
    let (st, overflow) = last.unwrap_or((Stats::default(), 0));
    wire::SimStats {
        stamp,
        step: sim.step_count(),
        sim_time: sim.sim_time(),
        particle_count: sim.len(),
        published_points: points,
        steps_per_second: rates.steps_per_second,
        publish_rate: rates.clouds_per_second,
        realtime_factor: rates.realtime_factor,
        kinetic_energy: st.ke_per_particle,
        max_speed: st.max_speed as f64,
        grid_overflow: overflow,
        backend: sim.backend_name(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_status_line_says_rates_factor_and_state() {
        let r = crate::ros::pacing::Rates { steps_per_second: 1.0, clouds_per_second: 30.0, realtime_factor: 0.5 };
        assert_eq!(status_report(&r, 1.0, 2, None), "1.0 steps/s, realtime factor 0.50 (asked 1), 30.0 clouds/s to 2 subscribers");
        assert!(status_report(&r, 1.0, 1, None).ends_with("to 1 subscriber"));
        assert!(status_report(&r, 1.0, 0, Some("paused")).ends_with("0 subscribers (paused)"));
    }
}
