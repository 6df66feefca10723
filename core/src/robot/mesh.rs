/*!
A link's collision geometry as triangles. Meshes are found as ROS finds them (`package://P/path`
under `<prefix>/share/P` of each ament prefix, then in `ROS_PACKAGE_PATH`; `file://` and absolute
paths; a relative path against the description file's directory), read within a size bound where
the caller's [`Access`] allows, and parsed by `mesh-loader` (STL binary and ASCII, OBJ, COLLADA).
The caller says where to look ([`MeshResolver`]): the library reads no environment variable.
The URDF's box, cylinder and capsule become triangles too, for the one fitting rule.
*/

use std::path::{Path, PathBuf};

use glam::Vec3;

use crate::textfile::{read_bytes_bounded, Access, TextFileError};

/// Largest mesh file, bytes.
pub const MAX_MESH_BYTES: u64 = 32 << 20;
/// Most triangles in one mesh (a collision mesh has hundreds to a few thousand).
pub const MAX_TRIANGLES: usize = 200_000;
/// Segments around a cylinder's axis: its polygon lies within 0.5% of the radius of the circle.
const SEGMENTS: usize = 32;

/// Triangles over shared vertices.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertices, m.
    pub vertices: Vec<Vec3>,
    /// Each triangle's three vertex indices, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// Why a mesh was not loaded (never with the file's content).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A `package://` URL naming a package no prefix or package path holds.
    #[error("package '{0}' is in no ament prefix (AMENT_PREFIX_PATH) and no ROS_PACKAGE_PATH directory")]
    NoPackage(String),
    /// A package name that is not one (`package://../x`).
    #[error("'{0}' is not a package name")]
    BadPackage(String),
    /// A relative path with nothing to resolve it against.
    #[error("a relative mesh path, and no description file to resolve it against")]
    Relative,
    /// A URL scheme other than `package://` and `file://`.
    #[error("not a package:// or file:// URL or a path")]
    Scheme,
    /// It could not be read (missing, not a regular file, too large, not allowed).
    #[error(transparent)]
    File(#[from] TextFileError),
    /// A file extension mesh-loader does not read.
    #[error("not an STL, OBJ or COLLADA (.dae) file")]
    Format,
    /// The parser refused it.
    #[error("not a readable {0} mesh")]
    Unreadable(&'static str),
    /// Beyond the triangle bound.
    #[error("{count} triangles: at most {max}")]
    TooManyTriangles {
        /// Triangles in the file.
        count: usize,
        /// The bound.
        max: usize,
    },
    /// No triangle, or a vertex that is not finite.
    #[error("no triangles, or a vertex that is not finite")]
    Degenerate,
}

/// Where a description's meshes are found and may be read: what the caller gathered from its
/// environment (`AMENT_PREFIX_PATH`, `ROS_PACKAGE_PATH`) and its settings.
#[derive(Clone, Debug, Default)]
pub struct MeshResolver {
    /// ament prefixes: package P's files under `<prefix>/share/P`.
    pub prefixes: Vec<PathBuf>,
    /// `ROS_PACKAGE_PATH` directories: a package is such a directory named P, or P inside one.
    pub package_path: Vec<PathBuf>,
    /// The description file's directory, for relative paths (None: none is given).
    pub base: Option<PathBuf>,
    /// Where meshes may be read.
    pub access: Access,
}

impl MeshResolver {
    /// A resolver over the caller's `AMENT_PREFIX_PATH` and `ROS_PACKAGE_PATH` values (each a
    /// `:`-separated list), the description file's directory `base` and more directories
    /// `dirs`. `restricted`: meshes are read only below those (a description that arrives over
    /// the network); else anywhere (the operator's own command line).
    pub fn from_paths(ament: &str, ros_package_path: &str, base: Option<&Path>, dirs: &[String], restricted: bool) -> Self {
        let list = |s: &str| s.split(':').filter(|p| !p.is_empty()).map(PathBuf::from).collect::<Vec<_>>();
        let (prefixes, package_path) = (list(ament), list(ros_package_path));
        let access = if restricted {
            let shares = prefixes.iter().map(|p| (p.join("share"), "an ament prefix's share directory".to_string()));
            let paths = package_path.iter().map(|p| (p.clone(), "ROS_PACKAGE_PATH".to_string()));
            let base_dir = base.map(|b| (b.to_path_buf(), "the robot description file's directory".to_string()));
            let extra = dirs.iter().map(|d| (PathBuf::from(d), "sphere_file_dirs".to_string()));
            Access::within(shares.chain(paths).chain(base_dir).chain(extra))
        } else {
            Access::anywhere()
        };
        Self { prefixes, package_path, base: base.map(Path::to_path_buf), access }
    }

    /// The file a mesh URL names.
    pub fn resolve(&self, url: &str) -> Result<PathBuf, MeshError> {
        if let Some(rest) = url.strip_prefix("package://") {
            let (package, rel) = rest.split_once('/').unwrap_or((rest, ""));
            return self.in_package(package).map(|root| root.join(rel));
        }
        if let Some(path) = url.strip_prefix("file://") {
            return Ok(PathBuf::from(path));
        }
        if url.contains("://") {
            return Err(MeshError::Scheme);
        }
        let path = Path::new(url);
        if path.is_absolute() {
            return Ok(path.to_path_buf());
        }
        self.base.as_ref().map(|b| b.join(path)).ok_or(MeshError::Relative)
    }

    /// A package's directory: the first ament prefix that has it, else the package path.
    fn in_package(&self, package: &str) -> Result<PathBuf, MeshError> {
        let named = |c: char| c.is_ascii_alphanumeric() || "_-".contains(c);
        if package.is_empty() || !package.chars().all(named) {
            return Err(MeshError::BadPackage(crate::registry::short(package)));
        }
        let shares = self.prefixes.iter().map(|p| p.join("share").join(package));
        let in_path = self.package_path.iter().flat_map(|d| {
            let itself = d.file_name().is_some_and(|n| n == package).then(|| d.clone());
            [Some(d.join(package)), itself].into_iter().flatten()
        });
        shares.chain(in_path).find(|d| d.is_dir()).ok_or_else(|| MeshError::NoPackage(package.to_string()))
    }

    /// The triangles of the mesh `url` names, each vertex scaled by `scale`.
    pub fn load(&self, url: &str, scale: Vec3) -> Result<TriMesh, MeshError> {
        let path = self.resolve(url)?;
        let ext = path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).unwrap_or_default();
        let format = match ext.as_str() {
            "stl" => "STL",
            "obj" => "OBJ",
            "dae" => "COLLADA",
            _ => return Err(MeshError::Format),
        };
        let bytes = read_bytes_bounded(&path, MAX_MESH_BYTES, &self.access)?;
        if let Some(count) = binary_stl_triangles(&bytes).filter(|&n| n > MAX_TRIANGLES) {
            return Err(MeshError::TooManyTriangles { count, max: MAX_TRIANGLES });
        }
        let loader = mesh_loader::Loader::default().merge_meshes(true);
        // An OBJ's material library is not read: a mesh names no other file the node opens.
        let no_other_file = |_: &Path| -> std::io::Result<Vec<u8>> { Err(std::io::Error::other("not read")) };
        let scene = loader.load_from_slice_with_reader(&bytes, &path, no_other_file).map_err(|_| MeshError::Unreadable(format))?;
        let mut out = TriMesh::default();
        for m in scene.meshes {
            let base = out.vertices.len() as u32;
            out.vertices.extend(m.vertices.iter().map(|v| Vec3::from(*v) * scale));
            out.triangles.extend(m.faces.iter().map(|f| f.map(|i| i + base)));
        }
        if out.triangles.len() > MAX_TRIANGLES {
            return Err(MeshError::TooManyTriangles { count: out.triangles.len(), max: MAX_TRIANGLES });
        }
        let n = out.vertices.len() as u32;
        if out.triangles.is_empty() || !out.vertices.iter().all(|v| v.is_finite()) || out.triangles.iter().flatten().any(|&i| i >= n) {
            return Err(MeshError::Degenerate);
        }
        Ok(out)
    }
}

/// A binary STL's triangle count from its header (None: not a binary STL of that size).
fn binary_stl_triangles(bytes: &[u8]) -> Option<usize> {
    let n = u32::from_le_bytes(bytes.get(80..84)?.try_into().ok()?) as usize;
    (bytes.len() == 84 + 50 * n).then_some(n)
}

/// A box of `size` (m) centred on the origin.
pub fn cuboid(size: Vec3) -> TriMesh {
    let h = size * 0.5;
    let vertices = (0..8).map(|k| Vec3::new(sign(k, 0) * h.x, sign(k, 1) * h.y, sign(k, 2) * h.z)).collect();
    // Two triangles a face, counter-clockwise from outside.
    let faces = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let triangles = faces.iter().flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]]).collect();
    TriMesh { vertices, triangles }
}

fn sign(k: usize, bit: usize) -> f32 {
    if k >> bit & 1 == 1 {
        1.0
    } else {
        -1.0
    }
}

/// A cylinder of `radius` and `length` (m) along z, centred on the origin.
pub fn cylinder(radius: f32, length: f32) -> TriMesh {
    let ring = |z: f32| {
        (0..SEGMENTS).map(move |k| {
            let a = k as f32 * std::f32::consts::TAU / SEGMENTS as f32;
            Vec3::new(radius * a.cos(), radius * a.sin(), z)
        })
    };
    let mut vertices: Vec<Vec3> = ring(-0.5 * length).chain(ring(0.5 * length)).collect();
    vertices.extend([Vec3::new(0.0, 0.0, -0.5 * length), Vec3::new(0.0, 0.0, 0.5 * length)]);
    let (s, bottom, top) = (SEGMENTS as u32, 2 * SEGMENTS as u32, 2 * SEGMENTS as u32 + 1);
    let mut triangles = Vec::with_capacity(4 * SEGMENTS);
    for k in 0..s {
        let j = (k + 1) % s;
        triangles.extend([[k, j, s + j], [k, s + j, s + k], [bottom, j, k], [top, s + k, s + j]]);
    }
    TriMesh { vertices, triangles }
}
