/*!
An entity from a URDF body: one link with `<collision>` geometry (spheres, boxes, cylinders,
capsules, meshes: fitted with spheres as a robot's links are, [`crate::robot`]), its
`<inertial>` for the mass, centre of mass and inertia (none: a uniform body of the particles'
density over its spheres), and its motion from how it is joined to `world`:

- a `fixed` joint from `world`: static;
- any other joint from `world` (`floating`, `prismatic`, ...): kinematic, moved by its twist;
- no joint to `world`: dynamic, a free body (as Gazebo spawns a model).

The description is checked as a robot's is (its size, no DTD or xacro, the parser's reason
shortened), and the fit stays within [`MAX_ENTITY_SPHERES`].
*/

use glam::{Mat3, Vec3};

use super::{Motion, Shape, MAX_ENTITY_SPHERES};
use crate::robot::mesh::MeshResolver;
use crate::robot::{self, FitOptions, RobotError, RobotModel};

/// Why a body description was refused; each maps to a `SpawnEntity` code.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SpawnError {
    /// Not a URDF body this node reads.
    #[error("{0}")]
    Parse(String),
    /// A mesh that cannot be found or read.
    #[error("{0}")]
    MissingAsset(String),
    /// More spheres than the budget.
    #[error("{0}")]
    OverBudget(String),
}

/// What a description gives: the URDF's name, the shape and the motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Described {
    /// The `<robot name>`.
    pub name: String,
    /// Spheres and mass properties.
    pub shape: Shape,
    /// How it moves.
    pub motion: Motion,
}

/// Reads a URDF body; `density` gives the mass of a body without `<inertial>`, `tolerance` the
/// fit's, `budget` the spheres the scene has left.
pub fn from_urdf(text: &str, resolver: &MeshResolver, density: f32, tolerance: f32, budget: usize) -> Result<Described, SpawnError> {
    let model = robot::parse(text).map_err(|e| SpawnError::Parse(format!("URDF: {e}")))?;
    let link = match model.links.as_slice() {
        [one] => one,
        [] => return Err(SpawnError::Parse("URDF: no link with <collision> geometry".into())),
        more => return Err(SpawnError::Parse(format!("URDF: {} links with <collision>: an entity is one rigid link", more.len()))),
    };
    let budget = budget.min(MAX_ENTITY_SPHERES);
    let single = RobotModel { links: vec![link.clone()], ..model.clone() };
    let fitted = robot::fit_robot(&single, resolver, FitOptions { tolerance, budget }).map_err(|e| match e {
        RobotError::Mesh { .. } => SpawnError::MissingAsset(e.to_string()),
        RobotError::OverBudget { .. } => SpawnError::OverBudget(format!("the body's spheres: {e}")),
        other => SpawnError::Parse(other.to_string()),
    })?;
    let spheres = fitted.set.links.into_iter().next().map(|l| l.spheres).unwrap_or_default();
    if spheres.is_empty() {
        return Err(SpawnError::Parse("URDF: its geometry fitted no sphere".into()));
    }
    let shape = match link.inertial {
        Some(i) => Shape { spheres, mass: i.mass, com: i.com, inertia: i.inertia },
        None => of_density(spheres, density),
    };
    let valid = shape.mass > 0.0 && shape.mass.is_finite() && shape.inertia.is_finite() && shape.inertia.determinant() > 0.0;
    if !valid {
        return Err(SpawnError::Parse("URDF: the <inertial> must give a positive mass and an invertible inertia".into()));
    }
    let joint = model.world_joints.iter().find(|(child, _)| *child == link.name);
    let motion = match joint {
        Some((_, true)) => Motion::Static,
        Some((_, false)) => Motion::Kinematic,
        None => Motion::Dynamic,
    };
    Ok(Described { name: model.name, shape, motion })
}

/// The mass properties of solid spheres of density `rho` (overlaps counted twice: a fitted
/// shape's spheres overlap little).
pub fn of_density(spheres: Vec<(Vec3, f32)>, rho: f32) -> Shape {
    let masses: Vec<f32> = spheres.iter().map(|(_, r)| rho * 4.0 / 3.0 * std::f32::consts::PI * r.powi(3)).collect();
    let mass: f32 = masses.iter().sum();
    let com = spheres.iter().zip(&masses).map(|((c, _), m)| *c * *m).sum::<Vec3>() / mass;
    let mut inertia = Mat3::ZERO;
    for ((c, r), m) in spheres.iter().zip(&masses) {
        // Each sphere's own inertia, moved to the centre of mass (parallel axes).
        let d = *c - com;
        let own = Mat3::from_diagonal(Vec3::splat(0.4 * m * r * r));
        inertia += own + *m * (Mat3::from_diagonal(Vec3::splat(d.length_squared())) - outer(d, d));
    }
    Shape { spheres, mass, com, inertia }
}

fn outer(a: Vec3, b: Vec3) -> Mat3 {
    Mat3::from_cols(a * b.x, a * b.y, a * b.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn urdf(body: &str, joint: &str) -> String {
        format!(r#"<robot name="thing"><link name="world"/><link name="body">{body}</link>{joint}</robot>"#)
    }

    const BALL: &str = r#"<collision><geometry><sphere radius="0.1"/></geometry></collision>"#;

    #[test]
    fn the_motion_follows_the_joint_to_world_and_the_mass_the_inertial() {
        let r = MeshResolver::default();
        let free = from_urdf(&urdf(BALL, ""), &r, 1000.0, 0.005, 512).unwrap();
        assert_eq!((free.name.as_str(), free.motion), ("thing", Motion::Dynamic));
        let m = 1000.0 * 4.0 / 3.0 * std::f32::consts::PI * 1e-3;
        assert!((free.shape.mass - m).abs() < 1e-4 * m);
        assert!((free.shape.inertia.x_axis.x - 0.4 * m * 0.01).abs() < 1e-6);
        let fixed = r#"<joint name="j" type="fixed"><parent link="world"/><child link="body"/></joint>"#;
        assert_eq!(from_urdf(&urdf(BALL, fixed), &r, 1000.0, 0.005, 512).unwrap().motion, Motion::Static);
        let moved = fixed.replace("fixed", "floating");
        assert_eq!(from_urdf(&urdf(BALL, &moved), &r, 1000.0, 0.005, 512).unwrap().motion, Motion::Kinematic);
        let inertial = r#"<inertial><origin xyz="0 0 0.01"/><mass value="2.5"/><inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" iyz="0"/></inertial>"#;
        let given = from_urdf(&urdf(&format!("{inertial}{BALL}"), ""), &r, 1000.0, 0.005, 512).unwrap();
        assert_eq!((given.shape.mass, given.shape.com), (2.5, Vec3::new(0.0, 0.0, 0.01)));
        assert_eq!(given.shape.inertia, Mat3::from_diagonal(Vec3::new(0.01, 0.02, 0.03)));
    }

    #[test]
    fn what_is_not_one_rigid_body_is_refused_with_the_reason() {
        let r = MeshResolver::default();
        let refused = |text: &str| from_urdf(text, &r, 1000.0, 0.005, 512).unwrap_err();
        assert!(matches!(refused("<robot"), SpawnError::Parse(_)));
        assert!(matches!(refused(&urdf("", "")), SpawnError::Parse(m) if m.contains("no link")));
        let two = format!(r#"<robot name="t"><link name="a">{BALL}</link><link name="b">{BALL}</link></robot>"#);
        assert!(matches!(refused(&two), SpawnError::Parse(m) if m.contains("one rigid link")));
        let mesh = r#"<collision><geometry><mesh filename="package://nowhere/m.stl"/></geometry></collision>"#;
        assert!(matches!(refused(&urdf(mesh, "")), SpawnError::MissingAsset(_)));
        let big = r#"<collision><geometry><box size="1 1 1"/></geometry></collision>"#;
        assert!(matches!(from_urdf(&urdf(big, ""), &r, 1000.0, 0.0005, 8).unwrap_err(), SpawnError::OverBudget(_)));
        let flat = r#"<inertial><mass value="1"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial>"#;
        assert!(matches!(refused(&urdf(&format!("{flat}{BALL}"), "")), SpawnError::Parse(m) if m.contains("invertible")));
    }

    #[test]
    fn a_shape_of_density_has_the_parallel_axis_inertia() {
        let s = of_density(vec![(Vec3::new(-0.1, 0.0, 0.0), 0.05), (Vec3::new(0.1, 0.0, 0.0), 0.05)], 1000.0);
        let m1 = 1000.0 * 4.0 / 3.0 * std::f32::consts::PI * 0.05f32.powi(3);
        assert!(s.com.length() < 1e-7);
        let iy = 2.0 * (0.4 * m1 * 0.0025 + m1 * 0.01);
        assert!((s.inertia.y_axis.y - iy).abs() < 1e-5 * iy, "{} vs {iy}", s.inertia.y_axis.y);
        assert!((s.inertia.x_axis.x - 2.0 * 0.4 * m1 * 0.0025).abs() < 1e-6);
    }
}
