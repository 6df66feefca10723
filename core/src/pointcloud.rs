/*!
Particles → PointCloud2 payload: a pure encoder with no DDS in sight (`ros/` wraps it into the
wire struct). Fields `x y z` FLOAT32 at offsets 0/4/8, then optionally `speed` FLOAT32, `rgb`
(a FLOAT32 whose bits are 0x00RRGGBB, as RViz reads it) and `vx vy vz` FLOAT32 (the velocity,
so a subscriber can sum the particles' momentum), in that order. Little endian, dense: a state
with a non-finite value is refused rather than published.
*/

use glam::Vec4;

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
}

/// The names of the optional fields, in the order they follow x, y, z.
const NAMES: [&str; 3] = ["speed", "rgb", "velocity"];

impl std::str::FromStr for CloudFields {
    type Err = String;
    /// A comma-separated list of `speed`, `rgb`, `velocity` (any order, spaces ignored; `""`:
    /// none).
    fn from_str(s: &str) -> Result<Self, String> {
        let mut f = CloudFields::default();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            match part {
                "speed" => f.speed = true,
                "rgb" => f.rgb = true,
                "velocity" => f.velocity = true,
                other => return Err(format!("unknown cloud field '{other}' (expected {})", NAMES.join(", "))),
            }
        }
        Ok(f)
    }
}

impl std::fmt::Display for CloudFields {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let on = [self.speed, self.rgb, self.velocity];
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

/// An encoded cloud (height 1).
#[derive(Clone, Debug, PartialEq)]
pub struct Cloud {
    /// Number of points.
    pub width: u32,
    /// Fields in order.
    pub fields: Vec<Field>,
    /// Bytes per point.
    pub point_step: u32,
    /// Bytes per row (= width * point_step).
    pub row_step: u32,
    /// Point data, little endian.
    pub data: Vec<u8>,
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
    let optional: [(&[&'static str], bool); 3] = [(&["speed"], extra.speed), (&["rgb"], extra.rgb), (&["vx", "vy", "vz"], extra.velocity)];
    for name in optional.iter().filter(|(_, on)| *on).flat_map(|(names, _)| names.iter().copied()) {
        out.push(Field { name, offset: 4 * out.len() as u32, datatype: FLOAT32, count: 1 });
    }
    out
}

/// Encodes positions (and speeds) of particles; refuses non-finite values.
pub fn encode(pos: &[Vec4], vel: &[Vec4], extra: CloudFields) -> Result<Cloud, NonFinite> {
    let fields = fields(extra);
    let point_step = 4 * fields.len() as u32;
    let max_speed = if extra.rgb { vel.iter().map(|v| v.truncate().length()).fold(0.0f32, f32::max) } else { 0.0 };
    if extra == CloudFields::default() && cfg!(target_endian = "little") {
        // x y z only (the default): 12 bytes a point into a zeroed buffer, no growth checks:
        // a quarter of the time of the general loop below at 1 M points (tools/cloud_cost.rs).
        // The state is checked in the same pass.
        let mut data = vec![0u8; pos.len() * 12];
        for (index, ((out, p), v)) in data.chunks_exact_mut(12).zip(pos).zip(vel).enumerate() {
            if !p.truncate().is_finite() || !v.truncate().is_finite() {
                return Err(NonFinite { index });
            }
            out.copy_from_slice(bytemuck::cast_slice(&[p.x, p.y, p.z]));
        }
        return Ok(Cloud { width: pos.len() as u32, fields, point_step, row_step: point_step * pos.len() as u32, data });
    }
    if let Some(index) = pos.iter().zip(vel).position(|(p, v)| !p.truncate().is_finite() || !v.truncate().is_finite()) {
        return Err(NonFinite { index });
    }
    // Little-endian f32 words straight into the payload, one point at a time (no per-byte work).
    let mut data: Vec<u8> = Vec::with_capacity(pos.len() * point_step as usize);
    let mut point = [0f32; 8];
    for (p, v) in pos.iter().zip(vel) {
        point[..3].copy_from_slice(&[p.x, p.y, p.z]);
        let mut k = 3;
        let speed = if extra.speed || extra.rgb { v.truncate().length() } else { 0.0 };
        if extra.speed {
            point[k] = speed;
            k += 1;
        }
        if extra.rgb {
            let t = if max_speed > 0.0 { speed / max_speed } else { 0.0 };
            point[k] = f32::from_bits(colormap(t));
            k += 1;
        }
        if extra.velocity {
            point[k..k + 3].copy_from_slice(&[v.x, v.y, v.z]);
            k += 3;
        }
        if cfg!(target_endian = "little") {
            data.extend_from_slice(bytemuck::cast_slice(&point[..k]));
        } else {
            point[..k].iter().for_each(|w| data.extend_from_slice(&w.to_le_bytes()));
        }
    }
    Ok(Cloud { width: pos.len() as u32, fields, point_step, row_step: point_step * pos.len() as u32, data })
}

/// Blue → cyan → green → yellow → red for t in 0..1, packed 0x00RRGGBB.
pub fn colormap(t: f32) -> u32 {
    let t = t.clamp(0.0, 1.0);
    let stops = [[48.0, 18.0, 59.0], [40.0, 188.0, 235.0], [100.0, 253.0, 106.0], [249.0, 186.0, 56.0], [122.0, 4.0, 3.0]];
    let x = t * (stops.len() - 1) as f32;
    let i = (x as usize).min(stops.len() - 2);
    let f = x - i as f32;
    let c: Vec<u32> = (0..3).map(|k| (stops[i][k] + (stops[i + 1][k] - stops[i][k]) * f).round() as u32).collect();
    (c[0] << 16) | (c[1] << 8) | c[2]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn xyz_bytes() {
        let pos = [Vec4::new(1.0, -2.0, 0.5, 0.0), Vec4::new(0.25, 0.0, 3.0, 9.0)];
        let vel = [Vec4::ZERO; 2];
        let c = encode(&pos, &vel, CloudFields::default()).unwrap();
        assert_eq!((c.width, c.point_step, c.row_step), (2, 12, 24));
        let names: Vec<_> = c.fields.iter().map(|f| (f.name, f.offset, f.datatype, f.count)).collect();
        assert_eq!(names, vec![("x", 0, 7, 1), ("y", 4, 7, 1), ("z", 8, 7, 1)]);
        let mut want = Vec::new();
        for x in [1.0f32, -2.0, 0.5, 0.25, 0.0, 3.0] {
            want.extend_from_slice(&x.to_le_bytes());
        }
        assert_eq!(c.data, want);
    }

    #[test]
    fn speed_and_rgb() {
        let pos = [Vec4::ZERO, Vec4::ONE];
        let vel = [Vec4::new(3.0, 4.0, 0.0, 0.0), Vec4::ZERO];
        let f: CloudFields = "speed, rgb".parse().unwrap();
        let c = encode(&pos, &vel, f).unwrap();
        assert_eq!(c.point_step, 20);
        assert_eq!(c.fields[3].name, "speed");
        assert_eq!(c.fields[4].offset, 16);
        let w = |i: usize| f32::from_le_bytes(c.data[4 * i..4 * i + 4].try_into().unwrap());
        assert_eq!(w(3), 5.0);
        assert_eq!(w(4).to_bits(), colormap(1.0));
        assert_eq!(w(9).to_bits(), colormap(0.0));
        assert_ne!(colormap(0.0), colormap(1.0));
        assert!("speed,bogus".parse::<CloudFields>().is_err());
        assert_eq!(f.to_string(), "speed,rgb");
    }

    #[test]
    fn velocity_follows_the_others() {
        let pos = [Vec4::ZERO, Vec4::ONE];
        let vel = [Vec4::new(3.0, 4.0, -1.5, 7.0), Vec4::new(0.0, 0.0, 2.0, 0.0)];
        let f: CloudFields = "velocity,speed".parse().unwrap();
        let c = encode(&pos, &vel, f).unwrap();
        let names: Vec<_> = c.fields.iter().map(|f| (f.name, f.offset)).collect();
        assert_eq!(names, [("x", 0), ("y", 4), ("z", 8), ("speed", 12), ("vx", 16), ("vy", 20), ("vz", 24)]);
        assert_eq!(c.point_step, 28);
        let w = |i: usize| f32::from_le_bytes(c.data[4 * i..4 * i + 4].try_into().unwrap());
        assert_eq!([w(4), w(5), w(6)], [3.0, 4.0, -1.5], "the velocity, not its w");
        assert_eq!([w(7 + 4), w(7 + 5), w(7 + 6)], [0.0, 0.0, 2.0]);
        assert_eq!(w(3), (3.0f32 * 3.0 + 16.0 + 2.25).sqrt());
        assert_eq!(f.to_string(), "speed,velocity");
        let all: CloudFields = "rgb,velocity,speed".parse().unwrap();
        assert_eq!(encode(&pos, &vel, all).unwrap().point_step, 32);
        assert!("speed,vel".parse::<CloudFields>().unwrap_err().contains("velocity"));
    }

    #[test]
    fn non_finite_is_refused() {
        let pos = [Vec4::ZERO, Vec4::new(f32::NAN, 0.0, 0.0, 0.0)];
        assert_eq!(encode(&pos, &[Vec4::ZERO; 2], CloudFields::default()), Err(NonFinite { index: 1 }));
        let vel = [Vec4::new(f32::INFINITY, 0.0, 0.0, 0.0), Vec4::ZERO];
        assert!(encode(&[Vec4::ZERO; 2], &vel, CloudFields::default()).is_err());
    }
}
