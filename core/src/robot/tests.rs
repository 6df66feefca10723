use glam::{Quat, Vec3};

use super::mesh::{cuboid, cylinder, MeshError, MeshResolver, TriMesh};
use super::*;
use crate::textfile::{Access, TextFileError};

/// Points on a unit sphere, spread evenly (a Fibonacci lattice).
fn directions(n: usize) -> impl Iterator<Item = Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..n).map(move |k| {
        let z = 1.0 - 2.0 * (k as f32 + 0.5) / n as f32;
        let (r, a) = ((1.0 - z * z).sqrt(), golden * k as f32);
        Vec3::new(r * a.cos(), r * a.sin(), z)
    })
}

/// Signed distance to a box of half-extents `h` centred on the origin (positive outside).
fn box_sd(p: Vec3, h: Vec3) -> f32 {
    let q = p.abs() - h;
    q.max(Vec3::ZERO).length() + q.max_element().min(0.0)
}

/// Signed distance to a z cylinder.
fn cylinder_sd(p: Vec3, radius: f32, length: f32) -> f32 {
    let d = glam::Vec2::new(p.truncate().length() - radius, p.z.abs() - 0.5 * length);
    d.max(glam::Vec2::ZERO).length() + d.max_element().min(0.0)
}

/// The fit's two bounds, by sampling: every surface point within `tol` of the union, every point
/// of the spheres' surfaces within `tol` outside the solid (`sd`).
fn assert_bounds(m: &TriMesh, spheres: &[(Vec3, f32)], tol: f32, sd: impl Fn(Vec3) -> f32) {
    assert!(!spheres.is_empty());
    let worst_gap = super::fit::check_points(m, 200, 12345)
        .into_iter()
        .map(|p| spheres.iter().map(|(c, r)| p.distance(*c) - r).fold(f32::INFINITY, f32::min))
        .fold(f32::MIN, f32::max);
    assert!(worst_gap <= tol * 1.0001, "a surface point {worst_gap} m outside the union (tol {tol})");
    let worst_out = spheres.iter().flat_map(|(c, r)| directions(200).map(move |d| *c + d * *r)).map(&sd).fold(f32::MIN, f32::max);
    assert!(worst_out <= tol * 1.0001 + 1e-6, "the union reaches {worst_out} m outside the solid (tol {tol})");
}

/// Points on the true surface of a box of half extents `h`: its corners, its edges and its faces.
fn box_surface(h: Vec3, n: usize) -> Vec<Vec3> {
    let mut out = Vec::new();
    for k in 0..n {
        let f = |i: usize| ((k * 7919 + i * 104729) % 1000) as f32 / 999.0 * 2.0 - 1.0;
        let (axis, side) = (k % 3, if k % 2 == 0 { 1.0 } else { -1.0 });
        let mut p = Vec3::new(f(1), f(2), f(3)) * h;
        p[axis] = side * h[axis];
        out.push(p);
        // The same point pushed onto an edge, and onto a corner.
        let mut e = p;
        e[(axis + 1) % 3] = side * h[(axis + 1) % 3];
        out.extend([e, Vec3::new(h.x * f(4).signum(), h.y * f(5).signum(), h.z * f(6).signum())]);
    }
    out
}

/// Points on the true surface of a cylinder: its side, its caps and its rims.
fn cylinder_surface(radius: f32, length: f32, n: usize) -> Vec<Vec3> {
    let mut out = Vec::new();
    for k in 0..n {
        let f = |i: usize| ((k * 7919 + i * 104729) % 1000) as f32 / 999.0;
        let a = f(1) * std::f32::consts::TAU;
        let (c, s) = (a.cos(), a.sin());
        let z = (f(2) - 0.5) * length;
        let r = radius * f(3).sqrt();
        let cap = if k % 2 == 0 { 0.5 * length } else { -0.5 * length };
        out.extend([Vec3::new(radius * c, radius * s, z), Vec3::new(r * c, r * s, cap), Vec3::new(radius * c, radius * s, cap)]);
    }
    out
}

/// Both bounds on the true surface `points` and the solid's distance `sd`.
fn assert_true_bounds(points: &[Vec3], spheres: &[(Vec3, f32)], tol: f32, sd: impl Fn(Vec3) -> f32, what: &str) {
    let gap = points.iter().map(|p| spheres.iter().map(|(c, r)| p.distance(*c) - r).fold(f32::INFINITY, f32::min)).fold(f32::MIN, f32::max);
    assert!(gap <= tol * 1.0001, "{what}: a surface point {gap} m outside the union (tol {tol})");
    let out = spheres.iter().flat_map(|(c, r)| directions(100).map(move |d| *c + d * *r)).map(&sd).fold(f32::MIN, f32::max);
    assert!(out <= tol * 1.0001 + 1e-6, "{what}: the union reaches {out} m outside the solid (tol {tol})");
}

#[test]
fn boxes_and_cylinders_are_packed_regularly_within_both_bounds_and_with_fewer_spheres_than_the_cover() {
    for (size, tol) in [
        (Vec3::new(0.2, 0.08, 0.05), 0.005),
        (Vec3::new(0.2, 0.08, 0.05), 0.002),
        (Vec3::new(0.022, 0.0088, 0.0038), 0.005),
        (Vec3::new(0.3, 0.3, 0.3), 0.01),
        (Vec3::new(0.001, 0.001, 0.001), 0.005),
    ] {
        let spheres = super::packing::cuboid(size, tol);
        let what = format!("box {size} at {tol}");
        assert_true_bounds(&box_surface(0.5 * size, 3000), &spheres, tol, |p| box_sd(p, 0.5 * size), &what);
        let r0 = spheres[0].1;
        assert!(spheres.iter().all(|s| s.1 == r0), "{what}: one radius");
        if size.min_element() > 0.01 {
            let cover = fit::fit_mesh(&cuboid(size), tol).len();
            assert!(spheres.len() < cover, "{what}: {} packed, {cover} by the cover", spheres.len());
        }
    }
    for (radius, length, tol) in [(0.09, 0.283, 0.005), (0.03, 0.2, 0.005), (0.03, 0.2, 0.002), (0.01, 0.005, 0.005), (0.2, 0.01, 0.01)] {
        let spheres = super::packing::cylinder(radius, length, tol);
        let what = format!("cylinder r {radius} l {length} at {tol}");
        assert_true_bounds(&cylinder_surface(radius, length, 3000), &spheres, tol, |p| cylinder_sd(p, radius, length), &what);
        if radius.min(length) > 0.02 {
            let cover = fit::fit_mesh(&cylinder(radius, length), tol).len();
            assert!(spheres.len() < cover, "{what}: {} packed, {cover} by the cover", spheres.len());
        }
    }
}

#[test]
fn a_box_and_a_cylinder_are_covered_within_the_tolerance_and_never_overshoot_it() {
    let tol = 0.005;
    let h = Vec3::new(0.1, 0.04, 0.025);
    let b = cuboid(2.0 * h);
    let spheres = fit::fit_mesh(&b, tol);
    assert_bounds(&b, &spheres, tol, |p| box_sd(p, h));
    let c = cylinder(0.04, 0.2);
    let spheres = fit::fit_mesh(&c, tol);
    // (The polygon lies inside the circle: its bounds checked against the true cylinder.)
    assert_bounds(&c, &spheres, tol, |p| cylinder_sd(p, 0.04, 0.2));
    assert!(spheres.len() < 400, "{} spheres for a 4 cm x 20 cm cylinder", spheres.len());
    // The same input, the same spheres.
    assert_eq!(fit::fit_mesh(&c, tol), spheres);
}

#[test]
fn a_capsule_is_its_spheres_and_a_sphere_itself() {
    let s = capsule(0.03, 0.2, 0.002);
    assert!(s.iter().all(|(_, r)| *r == 0.03) && s.first().unwrap().0.z == -0.1 && s.last().unwrap().0.z == 0.1);
    let step = s[1].0.z - s[0].0.z;
    assert!(0.03 - (0.03f32 * 0.03 - step * step / 4.0).sqrt() <= 0.002 + 1e-6, "the dip between two spheres");
}

/// `mesh` as a binary STL.
fn stl(mesh: &TriMesh) -> Vec<u8> {
    let mut out = vec![0u8; 80];
    out.extend((mesh.triangles.len() as u32).to_le_bytes());
    for t in &mesh.triangles {
        out.extend([0f32; 3].iter().flat_map(|x| x.to_le_bytes()));
        for i in t {
            out.extend(mesh.vertices[*i as usize].to_array().iter().flat_map(|x| x.to_le_bytes()));
        }
        out.extend([0u8, 0]);
    }
    out
}

/// A prefix (as AMENT_PREFIX_PATH lists) holding package `arm` with `meshes/link.stl`, a box.
fn prefix_with_mesh(dir: &std::path::Path, size: Vec3) -> MeshResolver {
    let meshes = dir.join("share/arm/meshes");
    std::fs::create_dir_all(&meshes).unwrap();
    std::fs::write(meshes.join("link.stl"), stl(&cuboid(size))).unwrap();
    MeshResolver {
        prefixes: vec![dir.to_path_buf()],
        access: Access::within([(dir.join("share"), "the ament prefixes".into())]),
        ..Default::default()
    }
}

const URDF: &str = r#"<?xml version="1.0"?>
<robot name="probe">
  <link name="base"><collision><geometry><box size="0.2 0.1 0.05"/></geometry></collision></link>
  <link name="arm">
    <collision><origin xyz="0 0 0.1" rpy="0 1.5707963 0"/><geometry><cylinder radius="0.03" length="0.2"/></geometry></collision>
    <collision><origin xyz="0.1 0 0"/><geometry><sphere radius="0.04"/></geometry></collision>
  </link>
  <link name="tool"><collision><origin xyz="0 0 0.05"/><geometry><mesh filename="package://arm/meshes/link.stl" scale="2 1 1"/></geometry></collision></link>
  <link name="no_geometry"/>
  <joint name="j1" type="fixed"><parent link="base"/><child link="arm"/></joint>
</robot>"#;

#[test]
fn a_urdf_with_primitives_and_a_package_mesh_is_fitted_link_by_link() {
    let dir = tempfile::tempdir().unwrap();
    let resolver = prefix_with_mesh(dir.path(), Vec3::new(0.05, 0.05, 0.05));
    let model = parse(URDF).unwrap();
    assert_eq!(model.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(), ["base", "arm", "tool"]);
    let fitted = fit_robot(&model, &resolver, FitOptions { tolerance: 0.005, budget: 4095 }).unwrap();
    assert_eq!((fitted.meshes, fitted.tolerance), (1, 0.005));
    // The links in the file's order, whichever thread fitted each.
    assert_eq!(fitted.set.links.iter().map(|l| l.name.as_str()).collect::<Vec<_>>(), ["base", "arm", "tool"]);
    let arm = &fitted.set.links[1];
    // The sphere is itself, at its origin.
    assert!(arm.spheres.contains(&(Vec3::new(0.1, 0.0, 0.0), 0.04)));
    // The cylinder turned onto x, around z = 0.1; the mesh scaled 2x along x, lifted 5 cm.
    let q = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
    let cyl: Vec<_> =
        arm.spheres.iter().filter(|s| s.1 != 0.04).map(|(c, r)| (q.inverse() * (*c - Vec3::new(0.0, 0.0, 0.1)), *r)).collect();
    assert_bounds(&cylinder(0.03, 0.2), &cyl, 0.005, |p| cylinder_sd(p, 0.03, 0.2));
    let tool: Vec<_> = fitted.set.links[2].spheres.iter().map(|(c, r)| (*c - Vec3::new(0.0, 0.0, 0.05), *r)).collect();
    let h = Vec3::new(0.05, 0.025, 0.025);
    assert_bounds(&cuboid(2.0 * h), &tool, 0.005, |p| box_sd(p, h));
    // A budget the asked tolerance overruns: coarser, evenly, and said.
    let total = fitted.set.total();
    let coarse = fit_robot(&model, &resolver, FitOptions { tolerance: 0.005, budget: total / 3 }).unwrap();
    assert!(coarse.tolerance > 0.005 && coarse.set.total() <= total / 3, "{} spheres at {}", coarse.set.total(), coarse.tolerance);
}

#[test]
fn bad_descriptions_are_refused_with_the_reason() {
    let e = |t: &str| parse(t).unwrap_err();
    assert!(matches!(e("not xml at all <<<"), RobotError::NotUrdf(_)));
    assert_eq!(
        e(r#"<robot name="r" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:include filename="a"/></robot>"#),
        RobotError::Xacro
    );
    assert_eq!(e(r#"<!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="&a;"/>"#), RobotError::Dtd);
    let many = format!(r#"<robot name="r">{}</robot>"#, r#"<link name="l"/>"#.repeat(2000));
    assert_eq!(e(&many), RobotError::TooManyLinks { count: 2000, max: MAX_URDF_LINKS });
    let huge = " ".repeat(MAX_DESCRIPTION_BYTES + 1);
    assert!(matches!(e(&huge), RobotError::TooLarge { .. }));
    let nan = URDF.replace(r#"radius="0.04""#, r#"radius="nan""#);
    assert!(matches!(e(&nan), RobotError::Geometry { ref link, .. } if link == "arm"));
    let negative = URDF.replace(r#"size="0.2 0.1 0.05""#, r#"size="0.2 -0.1 0.05""#);
    assert!(matches!(e(&negative), RobotError::Geometry { ref link, .. } if link == "base"));
}

#[test]
fn a_mesh_that_cannot_be_had_names_the_link_and_the_url() {
    let dir = tempfile::tempdir().unwrap();
    let resolver = prefix_with_mesh(dir.path(), Vec3::splat(0.05));
    let opts = FitOptions { tolerance: 0.005, budget: 4095 };
    let with = |url: &str| fit_robot(&parse(&URDF.replace("package://arm/meshes/link.stl", url)).unwrap(), &resolver, opts).unwrap_err();
    let mesh_error = |e: RobotError| match e {
        RobotError::Mesh { link, why, .. } if link == "tool" => why,
        other => panic!("{other:?}"),
    };
    assert_eq!(mesh_error(with("package://nowhere/m.stl")), MeshError::NoPackage("nowhere".into()));
    assert_eq!(mesh_error(with("package://../etc/m.stl")), MeshError::BadPackage("..".into()));
    assert!(matches!(mesh_error(with("package://arm/meshes/missing.stl")), MeshError::File(TextFileError::Io { .. })));
    assert!(matches!(mesh_error(with("file:///etc/passwd.stl")), MeshError::File(_)));
    assert_eq!(mesh_error(with("meshes/link.stl")), MeshError::Relative);
    assert_eq!(mesh_error(with("https://example.com/m.stl")), MeshError::Scheme);
    // A 2 GB file: refused by its size before a byte is read.
    let big = dir.path().join("share/arm/meshes/big.stl");
    std::fs::File::create(&big).unwrap().set_len(2 << 30).unwrap();
    let t0 = std::time::Instant::now();
    assert!(matches!(mesh_error(with("package://arm/meshes/big.stl")), MeshError::File(TextFileError::TooLarge { .. })));
    assert!(t0.elapsed().as_secs_f64() < 1.0);
    // Not a mesh.
    std::fs::write(dir.path().join("share/arm/meshes/text.stl"), "solid x\n garbage\n").unwrap();
    assert_eq!(mesh_error(with("package://arm/meshes/text.stl")), MeshError::Unreadable("STL"));
}

#[test]
fn a_huge_box_is_refused_over_budget_without_packing_it() {
    // A 60 m box at 5 mm would be 32 million spheres: each tolerance is counted first.
    let text = r#"<robot name="r"><link name="l"><collision><geometry><box size="60 60 60"/></geometry></collision></link></robot>"#;
    let model = parse(text).unwrap();
    let t0 = std::time::Instant::now();
    let e = fit_robot(&model, &MeshResolver::default(), FitOptions { tolerance: 0.005, budget: 512 }).unwrap_err();
    assert!(matches!(e, RobotError::OverBudget { .. }), "{e}");
    assert!(t0.elapsed().as_secs_f64() < 2.0, "{:?}", t0.elapsed());
    for (size, t) in [(Vec3::new(0.3, 0.2, 0.1), 0.005), (Vec3::splat(1.0), 0.02), (Vec3::new(0.05, 0.5, 0.05), 0.002)] {
        let n = packing::cuboid(size, t).len() as u64;
        assert!(packing::at_least(size, t) <= n, "{size} at {t}: {} > {n}", packing::at_least(size, t));
    }
}
