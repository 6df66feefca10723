/*!
`particles`, the cloud: packed by the engine into the message's own buffer (header and stamp
included), then written on a thread of its own, so a slow DDS write never delays the stepping;
one in flight, newer clouds win, the message buffers DDS lets go of reused.
*/

use std::sync::atomic::Ordering;
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use log::{error, warn};
use ros2_client::Publisher;

use crate::pointcloud::{CloudFields, CloudRequest, PackedCloud};
use crate::ros::outputs::{CloudCounts, Output, Setup, Turn};
use crate::ros::params::settings::NodeSettings;
use crate::ros::wire::qos;
use crate::ros::wire;
use crate::ros::NodeError;
use crate::sim::Simulation;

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

/// The cloud: its publisher thread and queue.
pub struct Cloud {
    /// Buffers for the next clouds' messages.
    pub buffers: Buffers,
    tx: Option<SyncSender<PackedCloud>>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// What the clouds have done (the thread counts them).
    counts: Arc<CloudCounts>,
    /// The writer (shared with the thread), for its matched subscriber count.
    publisher: Arc<Publisher<wire::PointCloud2>>,
    /// The last cloud was refused (said once until one is published again).
    refused: bool,
}

impl Cloud {
    /// Starts the thread that writes `particles`.
    pub fn new(s: &mut Setup) -> Result<Self, NodeError> {
        let publisher = s.names.publisher(s.node, "particles", &qos::cloud_qos(s.settings.qos))?;
        Self::start(publisher, s.counts.clone())
    }

    /// Starts the thread that writes to `publisher`, counting into `counts`.
    pub fn start(publisher: Publisher<wire::PointCloud2>, counts: Arc<CloudCounts>) -> Result<Self, NodeError> {
        let (tx, rx) = mpsc::sync_channel::<PackedCloud>(1);
        let buffers = Buffers::default();
        let home = buffers.clone();
        let publisher = Arc::new(publisher);
        let (writer, counted) = (publisher.clone(), counts.clone());
        let thread = std::thread::Builder::new()
            .name("cloud-publisher".into())
            .spawn(move || write_clouds(rx, &writer, &home, &counted))
            .map_err(|e| NodeError::Ros(e.to_string()))?;
        Ok(Self { buffers, tx: Some(tx), thread: Some(thread), counts, publisher, refused: false })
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
    ) -> Result<CloudRequest, wire::FramingError> {
        let width = crate::pointcloud::width(sim.len() as usize, max_points);
        let (head, tail) = wire::PointCloud2::framing(wire::Header { stamp, frame_id: frame_id.to_string() }, fields, width)?;
        // (The radius of the particles without their own: the simulation fills it in.)
        Ok(CloudRequest { fields, max_points, head, tail, buffer, radius: 0.0 })
    }

    /// Asks `sim` for the cloud of its state now, stamped `stamp`, with the settings' frame,
    /// fields and cap, into a buffer DDS gave back.
    pub fn ask(&mut self, sim: &mut Simulation, stamp: wire::Time, s: &NodeSettings) {
        let asked = Self::request(sim, stamp, &s.frame_id, (s.fields, s.cloud_max_points as usize), self.buffers.take())
            .map_err(|e| e.to_string())
            .and_then(|r| sim.request_cloud(r).map_err(|e| e.to_string()));
        if let Err(e) = asked {
            self.failed(&e);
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
            Err(e) => self.failed(&e.to_string()),
        }
    }

    /// A cloud not published, said once until one is again (a diverged state refuses every
    /// cloud: the error is not repeated 30 times a second).
    fn failed(&mut self, e: &str) {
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
fn write_clouds(rx: Receiver<PackedCloud>, publisher: &Publisher<wire::PointCloud2>, buffers: &Buffers, counts: &CloudCounts) {
    while let Ok(cloud) = rx.recv() {
        let points = cloud.width;
        match publisher.publish_serialized(buffers.lend(cloud.buffer)) {
            Ok(()) => {
                counts.published.fetch_add(1, Ordering::Relaxed);
                counts.points.store(points as u64, Ordering::Relaxed);
            }
            Err(e) => log::debug!("cloud not written: {e:?}"),
        }
    }
}

impl Output for Cloud {
    fn rate(&self, s: &NodeSettings) -> f64 {
        s.publish_rate
    }

    fn follows_changes(&self) -> bool {
        true
    }

    fn due(&mut self, t: &mut Turn) {
        self.counts.subscribers.store(self.publisher.get_subscription_count(t.node) as u64, Ordering::Relaxed);
        self.ask(t.sim, t.stamp, t.settings);
    }

    fn poll(&mut self, t: &mut Turn) {
        self.collect(t.sim);
    }

    fn stop(&mut self) {
        Cloud::stop(self);
    }
}
