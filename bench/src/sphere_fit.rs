//! The sphere fit of each mesh of a URDF (`robot::fit`): spheres, time, and the two
//! bounds checked by sampling (the worst surface point outside the union, the worst point of the
//! union outside the mesh). BENCHMARKS.md's robot table comes from here.
//!
//! ```text
//! AMENT_PREFIX_PATH=PREFIX cargo run --release -p particle_sim_bench --bin sphere_fit -- ROBOT.urdf [TOL]
//! ```

use std::time::Instant;

use particle_sim::robot::fit::{check_points, distance_to_mesh, fit_mesh, winding};
use particle_sim::robot::mesh::{MeshResolver, TriMesh};
use particle_sim::robot::{self, Geometry};

type Spheres = Vec<(glam::Vec3, f32)>;

/// The worst coverage gap and protrusion of `spheres` on `mesh`, m.
fn bounds(mesh: &TriMesh, spheres: &Spheres) -> (f32, f32) {
    let gap = check_points(mesh, 40, 7)
        .into_iter()
        .map(|p| spheres.iter().map(|(s, r)| p.distance(*s) - r).fold(f32::INFINITY, f32::min))
        .fold(f32::MIN, f32::max);
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let mut out = 0f32;
    for (c, r) in spheres {
        for k in 0..64 {
            let z = 1.0 - 2.0 * (k as f32 + 0.5) / 64.0;
            let (s, a) = ((1.0 - z * z).sqrt(), golden * k as f32);
            let q = *c + glam::Vec3::new(s * a.cos(), s * a.sin(), z) * *r;
            if winding(mesh, q).abs() < 0.5 {
                out = out.max(distance_to_mesh(mesh, q));
            }
        }
    }
    (gap, out)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let urdf = std::path::PathBuf::from(args.get(1).ok_or("usage: sphere_fit ROBOT.urdf [TOL]")?);
    let tol: f32 = args.get(2).map_or(Ok(0.005), |t| t.parse())?;
    let text = std::fs::read_to_string(&urdf)?;
    let model = robot::parse(&text)?;
    let env = |k: &str| std::env::var(k).unwrap_or_default();
    let resolver = MeshResolver::from_paths(&env("AMENT_PREFIX_PATH"), &env("ROS_PACKAGE_PATH"), urdf.parent(), &[], false);
    println!("| link | triangles | spheres | ms | worst gap (mm) | worst protrusion (mm) |");
    println!("| --- | --- | --- | --- | --- | --- |");
    let (mut total, mut total_ms) = (0usize, 0f64);
    for link in &model.links {
        for s in &link.shapes {
            let Geometry::Mesh { url, scale } = &s.geometry else { continue };
            let mesh = resolver.load(url, *scale)?;
            let t0 = Instant::now();
            let spheres = fit_mesh(&mesh, tol);
            let ms = t0.elapsed().as_secs_f64() * 1e3;
            let (gap, out) = bounds(&mesh, &spheres);
            (total, total_ms) = (total + spheres.len(), total_ms + ms);
            println!("| {} | {} | {} | {ms:.0} | {:.2} | {:.2} |", link.name, mesh.triangles.len(), spheres.len(), gap * 1e3, out * 1e3);
        }
    }
    println!("| all meshes | | {total} | {total_ms:.0} | | |");
    Ok(())
}
