/*!
Loading and saving particle state as PLY: writes `binary_little_endian` with `float x y z vx vy vz`
(and `wx wy wz radius`, the angular velocity and radius, for a granular state); reads binary
little endian or ASCII, any extra properties ignored (any scalar type), x/y/z required,
velocities and spins optional (0 when absent: no spin, the parameters' radius).
*/

use std::io::Write;
use std::path::Path;

use glam::Vec4;

use crate::error::PlyError;
use crate::particles::Particles;

/// Largest vertex count we accept from a file (the CPU backend's limit).
pub const MAX_VERTICES: u64 = crate::cpu::MAX_PARTICLES;

/// The temporary file a save to `path` writes first: beside it, in the same directory (so the
/// rename is atomic), named after it and this process.
fn temp_path(path: &Path) -> std::path::PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// Removes the temporaries of earlier saves to `path` whose process is gone (a save killed
/// with `kill -9` leaves one behind, as large as the state). A live process's stays.
fn reclaim_stale(path: &Path) {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name()) else { return };
    let dir = if dir.as_os_str().is_empty() { Path::new(".") } else { dir };
    let prefix = format!(".{}.", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let f = e.file_name().to_string_lossy().into_owned();
        let pid = f.strip_prefix(&prefix).and_then(|r| r.strip_suffix(".tmp")).and_then(|p| p.parse::<u32>().ok());
        if pid.is_some_and(|pid| pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists()) {
            match std::fs::remove_file(e.path()) {
                Ok(()) => log::info!("removed {} (left by an interrupted save)", e.path().display()),
                Err(err) => log::debug!("{}: {err}", e.path().display()),
            }
        }
    }
}

/// Checks that a file can be written at `path` (its directory exists and takes a new file),
/// before a long run that ends by saving there; reclaims the temporaries of interrupted saves.
pub fn check_writable(path: &Path) -> Result<(), PlyError> {
    reclaim_stale(path);
    let tmp = temp_path(path);
    let r = std::fs::File::create(&tmp).map(drop);
    let _ = std::fs::remove_file(&tmp);
    r.map_err(|cause| PlyError::Io { path: path.display().to_string(), cause })
}

/// Writes particles (in the given order) as binary little-endian PLY: to a temporary file beside
/// `path`, flushed and synced, then renamed over it, so a failed write (a full disk) leaves the
/// file that was there intact.
pub fn save(path: &Path, p: &Particles) -> Result<(), PlyError> {
    reclaim_stale(path);
    let tmp = temp_path(path);
    let r =
        write(&tmp, p).and_then(|_| std::fs::rename(&tmp, path).map_err(|cause| PlyError::Io { path: path.display().to_string(), cause }));
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

fn write(path: &Path, p: &Particles) -> Result<(), PlyError> {
    let io = |cause| PlyError::Io { path: path.display().to_string(), cause };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
    let spins = !p.spin.is_empty();
    let spin_props = if spins { "property float wx\nproperty float wy\nproperty float wz\nproperty float radius\n" } else { "" };
    write!(
        out,
        "ply\nformat binary_little_endian 1.0\ncomment particle_sim state\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n\
         property float vx\nproperty float vy\nproperty float vz\n{spin_props}end_header\n",
        p.len()
    )
    .map_err(io)?;
    let mut buf = Vec::with_capacity(p.len() * 40);
    for (i, (q, v)) in p.pos.iter().zip(&p.vel).enumerate() {
        for x in [q.x, q.y, q.z, v.x, v.y, v.z] {
            buf.extend_from_slice(&x.to_le_bytes());
        }
        if spins {
            p.spin[i].to_array().iter().for_each(|x| buf.extend_from_slice(&x.to_le_bytes()));
        }
    }
    out.write_all(&buf).map_err(io)?;
    let f = out.into_inner().map_err(|e| io(e.into_error()))?;
    f.sync_all().map_err(io)
}

/// The header of a PLY file ends within this many bytes.
pub const MAX_HEADER: u64 = 64 * 1024;

/// Most bytes one vertex takes: binary, `MAX_PROPERTIES` doubles; ASCII, that many numbers of up
/// to 32 characters and a separator each.
const MAX_PROPERTIES: u64 = 64;

/// Reads a PLY file: the header first (within [`MAX_HEADER`]), then no more of the body than the
/// header declares, so a file that never ends (`/dev/zero`) or lies about its size is refused
/// without reading or allocating past it.
pub fn load(path: &Path) -> Result<Particles, PlyError> {
    use std::io::Read;
    let io = |cause| PlyError::Io { path: path.display().to_string(), cause };
    let mut r = std::io::BufReader::new(std::fs::File::open(path).map_err(io)?);
    let mut bytes = Vec::new();
    (&mut r).take(MAX_HEADER).read_to_end(&mut bytes).map_err(io)?;
    let Some(end) = bytes.windows(11).position(|w| w == b"end_header\n") else {
        return Err(fmt_err(format!("no end_header line in the first {MAX_HEADER} bytes")));
    };
    let header = std::str::from_utf8(&bytes[..end]).map_err(|_| fmt_err("header is not text"))?;
    let (n, props) = declared(header);
    let row = props.min(MAX_PROPERTIES) * if header.contains("format ascii") { 33 } else { 8 };
    let body_limit = n.min(MAX_VERTICES) * row.max(1) + 1;
    let have = (bytes.len() - end - 11) as u64;
    (&mut r).take(body_limit.saturating_sub(have)).read_to_end(&mut bytes).map_err(io)?;
    parse(&bytes)
}

/// The vertex count and the number of vertex properties a header declares (0 if it does not
/// say; `parse` then says what is wrong).
fn declared(header: &str) -> (u64, u64) {
    let mut n = 0;
    let mut props = 0;
    let mut in_vertex = false;
    for w in header.lines().map(|l| l.split_whitespace().collect::<Vec<_>>()) {
        match w.as_slice() {
            ["element", "vertex", k] => {
                n = k.parse().unwrap_or(0);
                in_vertex = true;
            }
            ["element", ..] => in_vertex = false,
            ["property", ..] if in_vertex => props += 1,
            _ => {}
        }
    }
    (n, props)
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    BinaryLe,
}

struct Prop {
    name: String,
    size: usize,
    kind: char, // 'f' float, 'i' signed, 'u' unsigned
}

fn scalar(t: &str) -> Option<(usize, char)> {
    Some(match t {
        "char" | "int8" => (1, 'i'),
        "uchar" | "uint8" => (1, 'u'),
        "short" | "int16" => (2, 'i'),
        "ushort" | "uint16" => (2, 'u'),
        "int" | "int32" => (4, 'i'),
        "uint" | "uint32" => (4, 'u'),
        "float" | "float32" => (4, 'f'),
        "double" | "float64" => (8, 'f'),
        _ => return None,
    })
}

fn fmt_err(s: impl Into<String>) -> PlyError {
    PlyError::Format(s.into())
}

/// Parses PLY bytes.
pub fn parse(bytes: &[u8]) -> Result<Particles, PlyError> {
    let end = bytes.windows(11).position(|w| w == b"end_header\n").ok_or_else(|| fmt_err("no end_header line"))?;
    let header = std::str::from_utf8(&bytes[..end]).map_err(|_| fmt_err("header is not text"))?;
    let body = &bytes[end + 11..];
    let h = Header::parse(header)?;
    h.check_body_size(body)?;
    let mut out = Particles::new(Vec::with_capacity(h.n), Vec::with_capacity(h.n));
    let mut push = |values: &[f64]| h.push_vertex(values, &mut out);
    match h.format {
        Format::Ascii => h.read_ascii(body, &mut push)?,
        Format::BinaryLe => h.read_binary(body, &mut push)?,
    }
    Ok(out)
}

/// What a PLY header declares about the vertices.
struct Header {
    format: Format,
    /// Vertex count.
    n: usize,
    props: Vec<Prop>,
    /// Indices of x, y, z among `props`.
    xyz: [usize; 3],
    /// Indices of vx, vy, vz, where given.
    vel: [Option<usize>; 3],
    /// Indices of wx, wy, wz and radius, where given (none: no spin, the parameters' radius).
    spin: [Option<usize>; 4],
}

impl Header {
    fn parse(header: &str) -> Result<Self, PlyError> {
        let mut lines = header.lines().map(str::trim);
        if lines.next() != Some("ply") {
            return Err(fmt_err("missing 'ply' magic"));
        }
        let (mut format, mut vertices, mut props) = (None, None::<u64>, Vec::new());
        let (mut in_vertex, mut elements_before) = (false, false);
        for line in lines {
            let w: Vec<&str> = line.split_whitespace().collect();
            match w.as_slice() {
                ["format", "ascii", _] => format = Some(Format::Ascii),
                ["format", "binary_little_endian", _] => format = Some(Format::BinaryLe),
                ["format", f, ..] => return Err(fmt_err(format!("unsupported format '{f}'"))),
                ["comment", ..] | ["obj_info", ..] | [] => {}
                ["element", "vertex", n] => {
                    if vertices.is_some() {
                        return Err(fmt_err("two vertex elements"));
                    }
                    vertices = Some(vertex_count(n)?);
                    in_vertex = true;
                }
                ["element", ..] => {
                    elements_before |= vertices.is_none();
                    in_vertex = false;
                }
                ["property", "list", ..] if in_vertex => return Err(fmt_err("list properties on vertices are not supported")),
                ["property", t, name] if in_vertex => {
                    let (size, kind) = scalar(t).ok_or_else(|| fmt_err(format!("unknown property type '{t}'")))?;
                    props.push(Prop { name: name.to_string(), size, kind });
                }
                ["property", ..] => {}
                _ => return Err(fmt_err(format!("unexpected header line '{line}'"))),
            }
        }
        let format = format.ok_or_else(|| fmt_err("no format line"))?;
        let n = vertices.ok_or_else(|| fmt_err("no 'element vertex' line"))? as usize;
        if elements_before {
            return Err(fmt_err("elements before 'vertex' are not supported"));
        }
        let idx = |name: &str| props.iter().position(|p: &Prop| p.name == name);
        let xyz = match (idx("x"), idx("y"), idx("z")) {
            (Some(x), Some(y), Some(z)) => [x, y, z],
            _ => return Err(fmt_err("vertex element needs properties x, y and z")),
        };
        let vel = [idx("vx"), idx("vy"), idx("vz")];
        let spin = [idx("wx"), idx("wy"), idx("wz"), idx("radius")];
        Ok(Self { format, n, props, xyz, vel, spin })
    }

    /// The declared count against the body, before allocating for it: a binary row is the sum of
    /// its property sizes, an ASCII one at least a digit and a separator per property.
    fn check_body_size(&self, body: &[u8]) -> Result<(), PlyError> {
        let least = match self.format {
            Format::BinaryLe => self.stride(),
            Format::Ascii => 2 * self.props.len(),
        };
        if (body.len() as u64) < self.n as u64 * least as u64 {
            return Err(fmt_err(format!(
                "truncated: the header declares {} vertices (at least {} bytes) but the body holds {}",
                self.n,
                self.n * least,
                body.len()
            )));
        }
        Ok(())
    }

    fn stride(&self) -> usize {
        self.props.iter().map(|p| p.size).sum()
    }

    /// One vertex's values (in property order) as a particle; a non-finite one is refused.
    fn push_vertex(&self, values: &[f64], out: &mut Particles) -> Result<(), PlyError> {
        let g = |i: Option<usize>| i.map(|i| values[i] as f32).unwrap_or(0.0);
        let [x, y, z] = self.xyz;
        let q = Vec4::new(values[x] as f32, values[y] as f32, values[z] as f32, 0.0);
        let v = Vec4::new(g(self.vel[0]), g(self.vel[1]), g(self.vel[2]), 0.0);
        let s = Vec4::new(g(self.spin[0]), g(self.spin[1]), g(self.spin[2]), g(self.spin[3]));
        if !q.is_finite() || !v.is_finite() || !s.is_finite() {
            return Err(fmt_err(format!("vertex {} has a non-finite value", out.pos.len())));
        }
        if s.w < 0.0 {
            return Err(fmt_err(format!("vertex {} has a negative radius", out.pos.len())));
        }
        out.pos.push(q);
        out.vel.push(v);
        if self.spin.iter().any(Option::is_some) {
            out.spin.push(s);
        }
        Ok(())
    }

    fn read_ascii(&self, body: &[u8], push: &mut dyn FnMut(&[f64]) -> Result<(), PlyError>) -> Result<(), PlyError> {
        let text = std::str::from_utf8(body).map_err(|_| fmt_err("ASCII body is not text"))?;
        let mut rows = text.lines().filter(|l| !l.trim().is_empty());
        let mut values = vec![0f64; self.props.len()];
        for i in 0..self.n {
            let row = rows.next().ok_or_else(|| fmt_err(format!("truncated: {i} of {} vertices", self.n)))?;
            let f: Vec<&str> = row.split_whitespace().collect();
            if f.len() < values.len() {
                return Err(fmt_err(format!("vertex {i} has {} of {} values", f.len(), values.len())));
            }
            for (v, t) in values.iter_mut().zip(&f) {
                *v = t.parse().map_err(|_| fmt_err(format!("vertex {i}: bad number '{t}'")))?;
            }
            push(&values)?;
        }
        Ok(())
    }

    fn read_binary(&self, body: &[u8], push: &mut dyn FnMut(&[f64]) -> Result<(), PlyError>) -> Result<(), PlyError> {
        let stride = self.stride();
        if body.len() < self.n * stride {
            return Err(fmt_err(format!("truncated: {} bytes of vertex data, {} needed", body.len(), self.n * stride)));
        }
        let mut values = vec![0f64; self.props.len()];
        for row in body.chunks_exact(stride).take(self.n) {
            let mut off = 0;
            for (v, p) in values.iter_mut().zip(&self.props) {
                *v = p.read_le(&row[off..off + p.size]);
                off += p.size;
            }
            push(&values)?;
        }
        Ok(())
    }
}

impl Prop {
    /// The little-endian value in `b` (exactly `self.size` bytes).
    fn read_le(&self, b: &[u8]) -> f64 {
        match (self.kind, self.size) {
            ('f', 4) => f32::from_le_bytes(b.try_into().unwrap_or_default()) as f64,
            ('f', _) => f64::from_le_bytes(b.try_into().unwrap_or_default()),
            ('i', 1) => b[0] as i8 as f64,
            ('u', 1) => b[0] as f64,
            ('i', 2) => i16::from_le_bytes([b[0], b[1]]) as f64,
            ('u', 2) => u16::from_le_bytes([b[0], b[1]]) as f64,
            ('i', _) => i32::from_le_bytes(b.try_into().unwrap_or_default()) as f64,
            _ => u32::from_le_bytes(b.try_into().unwrap_or_default()) as f64,
        }
    }
}

fn vertex_count(n: &str) -> Result<u64, PlyError> {
    let n: u64 = n.parse().map_err(|_| fmt_err(format!("bad vertex count '{n}'")))?;
    if n > MAX_VERTICES {
        return Err(fmt_err(format!("{n} vertices exceeds the limit {MAX_VERTICES}")));
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_save_reclaims_the_temporaries_of_killed_saves_only() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("state.ply");
        // pid 2^31-1 is above any pid_max: its process is gone. pid 1 (init) is alive.
        let dead = dir.path().join(".state.ply.2147483647.tmp");
        let live = dir.path().join(".state.ply.1.tmp");
        let other = dir.path().join(".other.ply.2147483647.tmp");
        for f in [&dead, &live, &other] {
            std::fs::write(f, b"partial").unwrap();
        }
        save(&path, &sample()).unwrap();
        assert!(!dead.exists(), "a dead process's temporary stays");
        assert!(live.exists() && other.exists(), "a live process's or another file's temporary was removed");
        assert_eq!(load(&path).unwrap().len(), 2);
    }

    fn sample() -> Particles {
        Particles::new(
            vec![Vec4::new(0.1, 0.2, 0.3, 0.0), Vec4::new(-1.0, 0.5, 0.25, 0.0)],
            vec![Vec4::new(1.0, 2.0, 3.0, 0.0), Vec4::new(0.0, -0.5, 0.0, 0.0)],
        )
    }

    #[test]
    fn binary_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("s.ply");
        save(&f, &sample()).unwrap();
        assert_eq!(load(&f).unwrap(), sample());
        let bytes = std::fs::read(&f).unwrap();
        assert!(bytes.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
    }

    #[test]
    fn ascii_with_extra_properties() {
        let text = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty uchar red\n\
                    property float y\nproperty float z\nproperty float vx\nproperty float vy\nproperty float vz\n\
                    element face 0\nproperty list uchar int vertex_indices\nend_header\n\
                    0.1 255 0.2 0.3 1 2 3\n-1 0 0.5 0.25 0 -0.5 0\n";
        assert_eq!(parse(text.as_bytes()).unwrap(), sample());
    }

    #[test]
    fn bad_files_are_clear_errors() {
        let good = {
            let dir = tempfile::tempdir().unwrap();
            let f = dir.path().join("s.ply");
            save(&f, &sample()).unwrap();
            std::fs::read(&f).unwrap()
        };
        let truncated = &good[..good.len() - 5];
        assert!(parse(truncated).unwrap_err().to_string().contains("truncated"));
        let no_z = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 2\n";
        assert!(parse(no_z.as_bytes()).unwrap_err().to_string().contains("x, y and z"));
        assert!(parse(b"hello").is_err());
        let nan = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 nan 2\n";
        assert!(parse(nan.as_bytes()).unwrap_err().to_string().contains("non-finite"));
        let huge = "ply\nformat ascii 1.0\nelement vertex 99999999999\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
        assert!(parse(huge.as_bytes()).unwrap_err().to_string().contains("limit"));
        let short_ascii =
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n";
        assert!(parse(short_ascii.as_bytes()).unwrap_err().to_string().contains("truncated"));
        assert!(load(Path::new("/nonexistent/x.ply")).unwrap_err().to_string().contains("/nonexistent/x.ply"));
    }

    #[test]
    fn endless_or_lying_files_are_refused_before_reading_or_allocating_past_them() {
        let t = std::time::Instant::now();
        assert!(load(Path::new("/dev/zero")).unwrap_err().to_string().contains("no end_header"));
        // 60 M vertices declared, 12 bytes of body: refused on the sizes, nothing allocated.
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("lie.ply");
        let lie = "ply\nformat binary_little_endian 1.0\nelement vertex 60000000\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
        std::fs::write(&f, [lie.as_bytes(), &[0u8; 12]].concat()).unwrap();
        let e = load(&f).unwrap_err().to_string();
        assert!(e.contains("declares 60000000 vertices") && e.contains("holds 12"), "{e}");
        assert!(t.elapsed().as_secs() < 2, "{:?}", t.elapsed());
    }
}
