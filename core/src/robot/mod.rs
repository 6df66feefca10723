/*!
A robot from its URDF (what `robot_state_publisher` publishes on `robot_description`): every
link's `<collision>` geometry with its origin, parsed by `urdf-rs` after the text's bounds are
checked, then fitted with spheres ([`fit`]) into the same [`SphereSet`] a cuRobo sphere file
gives, so each link's spheres ride its TF frame.

A description is refused whole, with the reason and never more than a short piece of the text:
too large, a DTD (entities that expand), xacro left in (`xacro` is not run here), more links than
the bound, not URDF, a geometry that is not finite and positive, a link name that is not a frame
id, a mesh that cannot be found or read ([`mesh`]).
*/

pub mod fit;
pub mod mesh;
pub mod packing;
#[cfg(test)]
mod tests;

use std::collections::HashMap;

use glam::{EulerRot, Quat, Vec3};

use crate::sphere_set::{LinkSpheres, SphereSet};
use mesh::{MeshError, MeshResolver, TriMesh};

/// Largest description, bytes (a PR2's URDF is about 400 kB).
pub const MAX_DESCRIPTION_BYTES: usize = 4 << 20;
/// Most `<link>` elements.
pub const MAX_URDF_LINKS: usize = 1024;
/// The default fit tolerance, m (`sphere_fit_tolerance`).
pub const DEFAULT_TOLERANCE: f64 = 0.005;
/// The tolerances a fit takes, m: finer than half a millimetre costs spheres past any budget.
pub const TOLERANCE: (f64, f64) = (0.0005, 0.1);

/// A collision geometry in its link's frame.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    /// A sphere of this radius.
    Sphere(f32),
    /// A box of these side lengths.
    Cuboid(Vec3),
    /// A cylinder along z.
    Cylinder {
        /// Radius, m.
        radius: f32,
        /// Length, m.
        length: f32,
    },
    /// A capsule along z (a cylinder with half-sphere ends).
    Capsule {
        /// Radius, m.
        radius: f32,
        /// Length of the cylinder between the ends, m.
        length: f32,
    },
    /// A mesh file and its scale.
    Mesh {
        /// The URL as the URDF gives it.
        url: String,
        /// Per-axis scale.
        scale: Vec3,
    },
}

/// One `<collision>`: its origin in the link frame and its geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// Where the geometry's frame is in the link frame.
    pub origin: (Vec3, Quat),
    /// The geometry.
    pub geometry: Geometry,
}

/// A link with collision geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotLink {
    /// The link's name (its TF frame).
    pub name: String,
    /// Its `<collision>` elements.
    pub shapes: Vec<Shape>,
    /// Its `<inertial>`, when it gives a mass above 0.
    pub inertial: Option<Inertial>,
}

/// A link's `<inertial>`: mass, centre of mass and inertia tensor in the link frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertial {
    /// Mass, kg.
    pub mass: f32,
    /// Centre of mass in the link frame, m.
    pub com: Vec3,
    /// Inertia about the centre of mass, link axes, kg m^2.
    pub inertia: glam::Mat3,
}

/// A robot's links that have collision geometry, in the URDF's order.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotModel {
    /// The robot's name.
    pub name: String,
    /// The links with collision geometry (the others collide with nothing).
    pub links: Vec<RobotLink>,
    /// The joints whose parent is the `world` link: child link, and whether the joint is `fixed`.
    pub world_joints: Vec<(String, bool)>,
}

/// Why a robot description was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RobotError {
    /// Larger than the bound.
    #[error("{bytes} bytes: at most {max}")]
    TooLarge {
        /// Its size.
        bytes: usize,
        /// The bound.
        max: usize,
    },
    /// A document type declaration (its entities could expand without bound).
    #[error("a DTD (<!DOCTYPE or <!ENTITY): not accepted")]
    Dtd,
    /// Xacro not yet expanded.
    #[error("xacro left in (run xacro first: `xacro robot.urdf.xacro > robot.urdf`)")]
    Xacro,
    /// More links than the bound.
    #[error("{count} links: at most {max}")]
    TooManyLinks {
        /// Links in the text.
        count: usize,
        /// The bound.
        max: usize,
    },
    /// Not URDF (the parser's reason, shortened).
    #[error("not URDF ({0})")]
    NotUrdf(String),
    /// A link name that is not a TF frame id.
    #[error("link {0}: the name must be a frame id (1-256 letters, digits, _ / - .)")]
    LinkName(String),
    /// A geometry or origin that is not finite, or a size that is not positive.
    #[error("link {link}: {what}")]
    Geometry {
        /// The link.
        link: String,
        /// What is wrong.
        what: &'static str,
    },
    /// A mesh that could not be had.
    #[error("link {link}, mesh {url}: {why}")]
    Mesh {
        /// The link.
        link: String,
        /// The mesh's URL.
        url: String,
        /// Why.
        why: MeshError,
    },
    /// The description's file could not be read.
    #[error(transparent)]
    File(#[from] crate::textfile::TextFileError),
    /// More spheres than the budget even at the coarsest tolerance tried.
    #[error("more than {budget} spheres even at a tolerance of {tolerance} m")]
    OverBudget {
        /// The sphere budget.
        budget: usize,
        /// The coarsest tolerance tried, m.
        tolerance: f32,
    },
}

/// Checks the text's bounds, then parses it: the links with collision geometry.
pub fn parse(text: &str) -> Result<RobotModel, RobotError> {
    if text.len() > MAX_DESCRIPTION_BYTES {
        return Err(RobotError::TooLarge { bytes: text.len(), max: MAX_DESCRIPTION_BYTES });
    }
    if text.contains("<!DOCTYPE") || text.contains("<!ENTITY") {
        return Err(RobotError::Dtd);
    }
    if text.contains("xacro:") || text.contains("$(") {
        return Err(RobotError::Xacro);
    }
    let count = text.matches("<link").count();
    if count > MAX_URDF_LINKS {
        return Err(RobotError::TooManyLinks { count, max: MAX_URDF_LINKS });
    }
    let robot = urdf_rs::read_from_string(text).map_err(|e| RobotError::NotUrdf(crate::registry::short(&e.to_string())))?;
    let mut links = Vec::new();
    for link in robot.links.iter().filter(|l| !l.collision.is_empty()) {
        let shown = || crate::registry::short(&link.name);
        if !crate::sphere_set::is_frame_id(&link.name) {
            return Err(RobotError::LinkName(shown()));
        }
        let shapes = link.collision.iter().map(|c| shape(c).map_err(|what| RobotError::Geometry { link: shown(), what }));
        let shapes = shapes.collect::<Result<_, _>>()?;
        let inertial = inertial(&link.inertial).map_err(|what| RobotError::Geometry { link: shown(), what })?;
        links.push(RobotLink { name: link.name.clone(), shapes, inertial });
    }
    let world_joints = robot
        .joints
        .iter()
        .filter(|j| j.parent.link == "world")
        .map(|j| (j.child.link.clone(), matches!(j.joint_type, urdf_rs::JointType::Fixed)))
        .collect();
    Ok(RobotModel { name: robot.name, links, world_joints })
}

/// A link's `<inertial>`, checked: None when it gives no mass (URDF's default is 0).
fn inertial(i: &urdf_rs::Inertial) -> Result<Option<Inertial>, &'static str> {
    let m = i.mass.value;
    let t = &i.inertia;
    let values = [m, t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    let (xyz, rpy) = (i.origin.xyz, i.origin.rpy);
    if values.iter().chain(xyz.iter()).chain(rpy.iter()).any(|v| !v.is_finite()) || m < 0.0 {
        return Err("an inertial that is not finite, or a negative mass");
    }
    if m == 0.0 {
        return Ok(None);
    }
    let f = |x: f64| x as f32;
    let local = glam::Mat3::from_cols_array(&[t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz].map(f));
    let q = Quat::from_euler(EulerRot::ZYX, f(rpy[2]), f(rpy[1]), f(rpy[0]));
    let r = glam::Mat3::from_quat(q);
    let inertia = r * local * r.transpose();
    let com = Vec3::new(f(xyz[0]), f(xyz[1]), f(xyz[2]));
    Ok(Some(Inertial { mass: f(m), com, inertia }))
}

/// One `<collision>` element, checked.
fn shape(c: &urdf_rs::Collision) -> Result<Shape, &'static str> {
    let v = |a: &urdf_rs::Vec3| Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
    let (xyz, rpy) = (v(&c.origin.xyz), v(&c.origin.rpy));
    if !xyz.is_finite() || !rpy.is_finite() {
        return Err("an origin that is not finite");
    }
    // URDF's rpy: roll about x, then pitch about y, then yaw about z, all in the fixed frame.
    let rotation = Quat::from_euler(EulerRot::ZYX, rpy.z, rpy.y, rpy.x);
    let positive = |x: f64| x.is_finite() && x > 0.0;
    let geometry = match &c.geometry {
        urdf_rs::Geometry::Sphere { radius } if positive(*radius) => Geometry::Sphere(*radius as f32),
        urdf_rs::Geometry::Box { size } if size.iter().all(|s| positive(*s)) => Geometry::Cuboid(v(size)),
        urdf_rs::Geometry::Cylinder { radius, length } if positive(*radius) && positive(*length) => {
            Geometry::Cylinder { radius: *radius as f32, length: *length as f32 }
        }
        urdf_rs::Geometry::Capsule { radius, length } if positive(*radius) && *length >= 0.0 && length.is_finite() => {
            Geometry::Capsule { radius: *radius as f32, length: *length as f32 }
        }
        urdf_rs::Geometry::Mesh { filename, scale } => {
            let scale = scale.as_ref().map_or(Vec3::ONE, v);
            if !scale.is_finite() || scale.min_element() <= 0.0 {
                return Err("a mesh scale that is not finite and positive");
            }
            Geometry::Mesh { url: filename.clone(), scale }
        }
        _ => return Err("a size that is not finite and positive"),
    };
    Ok(Shape { origin: (xyz, rotation), geometry })
}

/// How to fit: the tolerance and the most spheres the whole robot may take.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FitOptions {
    /// Coverage and protrusion tolerance, m.
    pub tolerance: f32,
    /// Most spheres over every link.
    pub budget: usize,
}

/// A robot fitted: its links' spheres, the tolerance reached (the asked one, or coarser where
/// the budget made it), and the meshes read.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    /// The spheres, one entry a link (its notes say the fit).
    pub set: SphereSet,
    /// The tolerance the fit reached, m.
    pub tolerance: f32,
    /// Mesh files read.
    pub meshes: usize,
}

/// Reads every mesh of `model` (each file once) and fits every link within `opts`: the asked
/// tolerance, coarsened by 1.5x steps until the robot fits the budget.
pub fn fit_robot(model: &RobotModel, resolver: &MeshResolver, opts: FitOptions) -> Result<Fitted, RobotError> {
    let mut meshes: HashMap<(String, [u32; 3]), TriMesh> = HashMap::new();
    for link in &model.links {
        for s in &link.shapes {
            if let Geometry::Mesh { url, scale } = &s.geometry {
                let key = (url.clone(), scale.to_array().map(f32::to_bits));
                if let std::collections::hash_map::Entry::Vacant(slot) = meshes.entry(key) {
                    slot.insert(resolver.load(url, *scale).map_err(|why| RobotError::Mesh {
                        link: crate::registry::short(&link.name),
                        url: crate::registry::short(url),
                        why,
                    })?);
                }
            }
        }
    }
    let mut tolerance = opts.tolerance;
    for _ in 0..12 {
        if at_least(model, tolerance) <= opts.budget as u64 {
            if let Some(links) = fit_within(model, &meshes, tolerance, opts.budget) {
                let note = format!("fitted within {tolerance:.4} m");
                return Ok(Fitted { set: SphereSet { links, notes: vec![note] }, tolerance, meshes: meshes.len() });
            }
        }
        tolerance *= 1.5;
    }
    Err(RobotError::OverBudget { budget: opts.budget, tolerance })
}

/// At least how many spheres the boxes and cylinders of `model` take at `tolerance` (a cylinder
/// as a box of its radius a side and its length, whose surface is less), counted without packing.
fn at_least(model: &RobotModel, tolerance: f32) -> u64 {
    let shapes = model.links.iter().flat_map(|l| l.shapes.iter());
    let count = |g: &Geometry| match g {
        Geometry::Cuboid(size) => packing::at_least(*size, tolerance),
        Geometry::Cylinder { radius, length } => packing::at_least(Vec3::new(*radius, *radius, *length), tolerance),
        _ => 0,
    };
    shapes.map(|s| count(&s.geometry)).sum()
}

/// Every link fitted within `tolerance`, or `None` as soon as the spheres pass `budget` (the
/// rest of a pass that cannot fit is not worth its time). Links are fitted on every core, each
/// one whole by one thread, so the result does not depend on how many there are.
fn fit_within(
    model: &RobotModel,
    meshes: &HashMap<(String, [u32; 3]), TriMesh>,
    tolerance: f32,
    budget: usize,
) -> Option<Vec<LinkSpheres>> {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let (next, total) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(model.links.len()).max(1);
    let work = || {
        let mut done = Vec::new();
        while total.load(Relaxed) <= budget {
            let i = next.fetch_add(1, Relaxed);
            let Some(link) = model.links.get(i) else { break };
            let fitted = fit_link(link, meshes, tolerance);
            total.fetch_add(fitted.spheres.len(), Relaxed);
            done.push((i, fitted));
        }
        done
    };
    let mut links: Vec<(usize, LinkSpheres)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads).map(|_| s.spawn(work)).collect();
        handles.into_iter().flat_map(|h| h.join().unwrap_or_default()).collect()
    });
    if total.load(Relaxed) > budget || links.len() != model.links.len() {
        return None;
    }
    links.sort_by_key(|(i, _)| *i);
    Some(links.into_iter().map(|(_, l)| l).collect())
}

/// One link's spheres: each shape's, moved by its origin.
fn fit_link(link: &RobotLink, meshes: &HashMap<(String, [u32; 3]), TriMesh>, tol: f32) -> LinkSpheres {
    let mut spheres = Vec::new();
    for s in &link.shapes {
        let local = match &s.geometry {
            Geometry::Sphere(r) => vec![(Vec3::ZERO, *r)],
            Geometry::Capsule { radius, length } => capsule(*radius, *length, tol),
            Geometry::Cuboid(size) => packing::cuboid(*size, tol),
            Geometry::Cylinder { radius, length } => packing::cylinder(*radius, *length, tol),
            Geometry::Mesh { url, scale } => {
                meshes.get(&(url.clone(), scale.to_array().map(f32::to_bits))).map_or_else(Vec::new, |m| fit::fit_mesh(m, tol))
            }
        };
        let (t, q) = s.origin;
        spheres.extend(local.into_iter().map(|(c, r)| (t + q * c, r)));
    }
    LinkSpheres { name: link.name.clone(), spheres }
}

/// A capsule exactly: spheres of its radius along its axis, close enough that the dips between
/// two stay within `tol` of its side (and nothing sticks out).
fn capsule(radius: f32, length: f32, tol: f32) -> Vec<(Vec3, f32)> {
    let t = tol.min(radius);
    let step = 2.0 * (radius * radius - (radius - t) * (radius - t)).sqrt();
    let n = (length / step).ceil().max(1.0) as usize;
    (0..=n).map(|k| (Vec3::new(0.0, 0.0, -0.5 * length + length * k as f32 / n as f32), radius)).collect()
}
