/*!
The PointCloud2 payload of particles, with no DDS in sight (`ros/` frames it into the message):
its layout, the subset rule, and the request and result every engine's pack stage uses
(`shaders/pack.wgsl` on the GPU, `cpu/pack.rs` its twin). Fields `x y z` FLOAT32 at offsets
0/4/8, then optionally `speed` FLOAT32, `rgb` (a FLOAT32 whose bits are 0x00RRGGBB, as RViz
reads it), `vx vy vz` FLOAT32 (the velocity, so a subscriber can sum the particles'
momentum), `wx wy wz` FLOAT32 (the angular velocity, rad/s) and `radius` FLOAT32 (m), in that
order. Little endian, dense: a state with a non-finite value is refused
rather than published.
*/

/// sensor_msgs/PointField datatype FLOAT32.
pub const FLOAT32: u8 = 7;

/// Optional fields after x, y, z.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CloudFields {
    /// `speed`: |v|, m/s.
    pub speed: bool,
    /// `rgb`: colour by speed (turbo-like map from 0 to the frame's largest speed).
    pub rgb: bool,
    /// `velocity`: `vx vy vz`, m/s.
    pub velocity: bool,
    /// `spin`: `wx wy wz`, the angular velocity, rad/s (0 under the seed's law).
    pub spin: bool,
    /// `radius`: each particle's radius, m.
    pub radius: bool,
}

/// The names of the optional fields, in the order they follow x, y, z.
const NAMES: [&str; 5] = ["speed", "rgb", "velocity", "spin", "radius"];

impl std::str::FromStr for CloudFields {
    type Err = crate::params::ChoiceError;
    /// A comma-separated list of `speed`, `rgb`, `velocity` (any order, spaces ignored; `""`:
    /// none).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut f = CloudFields::default();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            match part {
                "speed" => f.speed = true,
                "rgb" => f.rgb = true,
                "velocity" => f.velocity = true,
                "spin" => f.spin = true,
                "radius" => f.radius = true,
                other => return Err(crate::params::ChoiceError { given: crate::params::short(other), accepted: NAMES.join(", ") }),
            }
        }
        Ok(f)
    }
}

impl std::fmt::Display for CloudFields {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let on = [self.speed, self.rgb, self.velocity, self.spin, self.radius];
        let names: Vec<&str> = NAMES.iter().zip(on).filter(|(_, on)| *on).map(|(n, _)| *n).collect();
        write!(f, "{}", names.join(","))
    }
}

impl crate::registry::Field for CloudFields {
    fn value(&self) -> crate::registry::Value {
        crate::registry::Value::Text(self.to_string())
    }
    fn put(&mut self, v: &crate::registry::Value) -> bool {
        crate::registry::put_text(self, v, |s| s.parse().ok())
    }
}

/// One field description.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Field {
    /// Name.
    pub name: &'static str,
    /// Byte offset in the point.
    pub offset: u32,
    /// Datatype code (7 = FLOAT32).
    pub datatype: u8,
    /// Elements.
    pub count: u32,
}

/// A state that cannot be published.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("particle {index} has a non-finite position or velocity; cloud not published")]
pub struct NonFinite {
    /// Storage index of the first bad particle.
    pub index: usize,
}

/// Field layout for a set of optional fields.
pub fn fields(extra: CloudFields) -> Vec<Field> {
    let mut out: Vec<Field> =
        ["x", "y", "z"].iter().enumerate().map(|(i, n)| Field { name: n, offset: 4 * i as u32, datatype: FLOAT32, count: 1 }).collect();
    let optional: [(&[&'static str], bool); 5] = [
        (&["speed"], extra.speed),
        (&["rgb"], extra.rgb),
        (&["vx", "vy", "vz"], extra.velocity),
        (&["wx", "wy", "wz"], extra.spin),
        (&["radius"], extra.radius),
    ];
    for name in optional.iter().filter(|(_, on)| *on).flat_map(|(names, _)| names.iter().copied()) {
        out.push(Field { name, offset: 4 * out.len() as u32, datatype: FLOAT32, count: 1 });
    }
    out
}

/// Bytes per point of a cloud with these fields.
pub fn point_step(extra: CloudFields) -> u32 {
    4 * (3 + extra.speed as u32 + extra.rgb as u32 + 3 * extra.velocity as u32 + 3 * extra.spin as u32 + extra.radius as u32)
}

/// Points in a cloud of `n` particles asked for at most `max` (0: all).
pub fn width(n: usize, max: usize) -> usize {
    if max == 0 || n <= max {
        n
    } else {
        max
    }
}

/// The particle id of point `k` of a cloud of at most `max` of `n` particles, when there are
/// more than `max`: `floor(k n / max)`, spread evenly over the ids and the same particles every
/// frame, whatever the storage order. (Below `max`, every particle in storage order.)
pub fn subset_id(k: usize, n: usize, max: usize) -> usize {
    (k as u128 * n as u128 / max as u128) as usize
}

/// A cloud asked of an engine: its fields, at most how many points (0: all), and the bytes the
/// caller's message has before and after the payload (its header, which holds the stamp, and
/// its tail), so the whole message is written once, in place, and its stamp comes back with it.
/// `head` is made for [`width`] of the engine's particle count and `max_points`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CloudRequest {
    /// Fields after x, y, z.
    pub fields: CloudFields,
    /// At most this many points (0: every particle).
    pub max_points: usize,
    /// Bytes before the payload.
    pub head: Vec<u8>,
    /// Bytes after it.
    pub tail: Vec<u8>,
    /// The radius of a particle without one of its own (the parameters' `particle_radius`).
    pub radius: f32,
    /// A buffer to write the message into, reused (the last message's, given back): a fresh
    /// one of a large cloud costs more in page faults than packing into it. Empty: a new one.
    pub buffer: Vec<u8>,
}

/// A cloud's payload written once, between the request's head and tail, into the buffer of the
/// message that carries it: little endian, `point_step` bytes a point in [`fields`]' layout,
/// dense (a non-finite state is refused before it gets here).
#[derive(Clone, Debug, PartialEq)]
pub struct PackedCloud {
    /// Fields after x, y, z.
    pub fields: CloudFields,
    /// Steps done when the state was taken.
    pub step: u64,
    /// Simulated time then, s.
    pub sim_time: f64,
    /// Points.
    pub width: u32,
    /// The request's head, the payload (`width * point_step` bytes), the request's tail.
    pub buffer: Vec<u8>,
    /// Where the payload is in `buffer`.
    pub payload: std::ops::Range<usize>,
}

impl PackedCloud {
    /// The message of `req` in its buffer: `req.head`, the payload of `width` points written by
    /// `fill` (an error refuses the cloud), `req.tail`; `tag`: (step, simulated time) of the
    /// state. A reused buffer of the same size is written over, not cleared first.
    pub fn build<E>(
        mut req: CloudRequest,
        tag: (u64, f64),
        width: usize,
        fill: impl FnOnce(&mut [u8]) -> Result<(), E>,
    ) -> Result<Self, E> {
        let (head, bytes) = (req.head.len(), width * point_step(req.fields) as usize);
        let mut buffer = std::mem::take(&mut req.buffer);
        buffer.resize(head + bytes + req.tail.len(), 0);
        buffer[..head].copy_from_slice(&req.head);
        fill(&mut buffer[head..head + bytes])?;
        buffer[head + bytes..].copy_from_slice(&req.tail);
        Ok(Self { fields: req.fields, step: tag.0, sim_time: tag.1, width: width as u32, buffer, payload: head..head + bytes })
    }

    /// Bytes per point.
    pub fn point_step(&self) -> u32 {
        point_step(self.fields)
    }

    /// The point data.
    pub fn payload(&self) -> &[u8] {
        &self.buffer[self.payload.clone()]
    }
}

/// Blue → cyan → green → yellow → red for t in 0..1, packed 0x00RRGGBB.
#[inline]
pub fn colormap(t: f32) -> u32 {
    let t = t.clamp(0.0, 1.0);
    let stops = [[48.0, 18.0, 59.0], [40.0, 188.0, 235.0], [100.0, 253.0, 106.0], [249.0, 186.0, 56.0], [122.0, 4.0, 3.0]];
    let x = t * (stops.len() - 1) as f32;
    let i = (x as usize).min(stops.len() - 2);
    let f = x - i as f32;
    // floor(x + 0.5), not round(): WGSL's round() goes to even at .5; the GPU twin matches this.
    // (The channels are >= 0, so the cast's truncation is the floor, without a libm call.)
    let c: [u32; 3] = std::array::from_fn(|k| (stops[i][k] + (stops[i + 1][k] - stops[i][k]) * f + 0.5) as u32);
    (c[0] << 16) | (c[1] << 8) | c[2]
}
