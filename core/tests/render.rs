//! Offscreen rendering on the software adapter: pixels against the camera's projection, from
//! host particles (any engine) and, through the facade, from the GPU engine's buffers and from
//! the CPU engine.

use glam::{Vec3, Vec4};

use particle_sim_core::gpu::context::GpuContext;
use particle_sim_core::gpu::engine::GpuEngine;
use particle_sim_core::params::Preset;
use particle_sim_core::particles::Particles;
use particle_sim_core::render::{Camera, Coloring, Frame, HostRenderer, SceneView};
use particle_sim_core::sim::Simulation;
use particle_sim_core::stages::Tuning;

/// Draws host particles (the renderer the CPU backend uses).
fn draw(particles: &Particles, cam: &Camera, view: &SceneView) -> Result<Frame, particle_sim_core::error::SimError> {
    HostRenderer::open().expect("a wgpu adapter (lavapipe in CI)").submit(particles, &[], cam, view)?.wait()
}

fn bare_view(radius: f32, max_speed: Option<f32>) -> SceneView {
    SceneView { radius, world: None, color_by_speed: max_speed }
}

#[test]
fn one_particle_lights_its_pixel_and_not_the_corners() {
    let at = Vec3::new(0.1, -0.2, 0.3);
    let one = Particles::new(vec![at.extend(0.0)], vec![Vec4::ZERO]);
    let cam = Camera {
        eye: at + Vec3::new(0.3, 0.4, 1.5),
        target: at + Vec3::new(0.05, 0.0, 0.0),
        up: Vec3::Y,
        fov_y_deg: 40.0,
        width: 160,
        height: 120,
    };
    let f = draw(&one, &cam, &bare_view(0.05, None)).unwrap();
    assert_eq!((f.width, f.height, f.rgb.len()), (160, 120, 160 * 120 * 3));
    let (x, y) = cam.project(at).unwrap();
    assert!(f.is_lit(x as u32, y as u32, 10), "pixel {x},{y} of the particle is {:?}", f.pixel(x as u32, y as u32));
    for (cx, cy) in [(0, 0), (159, 0), (0, 119), (159, 119)] {
        assert!(!f.is_lit(cx, cy, 2), "corner {cx},{cy} is {:?}", f.pixel(cx, cy));
    }
    // The sphere's projected radius is about r * focal / distance.
    let (fx, _, _, _) = cam.intrinsics();
    let r_px = 0.05 * fx as f32 / (cam.eye - at).length();
    let lit = (0..120).flat_map(|y| (0..160).map(move |x| (x, y))).filter(|&(x, y)| f.is_lit(x, y, 10)).count() as f32;
    let disc = std::f32::consts::PI * r_px * r_px;
    assert!((lit - disc).abs() < 0.35 * disc, "lit {lit} px vs disc {disc}");
}

#[test]
fn every_collider_sphere_is_drawn_on_either_engine() {
    // No particle in view; a body of three spheres where the camera looks. The GPU engine draws
    // them from its buffers, the CPU engine's renderer from host memory: the same pixels.
    use particle_sim_core::bodies::{Body, Sphere};
    let mut p = Preset::Default.params();
    p.collider_radius = 0.0;
    let centers = [Vec3::new(-0.3, 0.0, 1.2), Vec3::new(0.0, 0.0, 1.2), Vec3::new(0.3, 0.0, 1.2)];
    let cam =
        Camera { eye: Vec3::new(0.0, -2.0, 1.2), target: Vec3::new(0.0, 0.0, 1.2), up: Vec3::Z, fov_y_deg: 40.0, width: 160, height: 120 };
    let mut frames = Vec::new();
    let gpu = GpuEngine::with_tuning(GpuContext::for_tests().unwrap(), Tuning::default()).unwrap();
    for engine in [Box::new(gpu) as Box<dyn particle_sim_core::engine::Engine>, Box::new(particle_sim_core::cpu::CpuEngine::new())] {
        let mut sim = Simulation::new(engine, p, 64, Default::default(), 1).unwrap();
        let spheres = centers.iter().map(|c| Sphere { center: *c, radius: 0.08, velocity: Vec3::ZERO }).collect();
        sim.set_bodies(vec![Body { spheres, ..Body::default() }]).unwrap();
        let f = sim.render(&cam, Coloring::Fixed).unwrap();
        for c in centers {
            let (x, y) = cam.project(c).unwrap();
            assert!(f.is_lit(x as u32, y as u32, 10), "{}: sphere at {c} not drawn at {x},{y}", sim.backend_name());
        }
        let between = cam.project(Vec3::new(0.15, 0.0, 1.2)).unwrap();
        assert!(!f.is_lit(between.0 as u32, between.1 as u32, 10), "between the spheres is lit");
        frames.push(f.rgb);
    }
    assert_eq!(frames[0], frames[1], "the engines' frames differ");
}

#[test]
fn the_nearer_sphere_wins_the_depth_test() {
    let (near, far) = (Vec3::new(0.0, 0.0, 0.5), Vec3::new(0.0, 0.0, 0.0));
    // Drawn far-last, so only the depth test puts the near (fast, red) one in front.
    let parts = Particles::new(vec![near.extend(0.0), far.extend(0.0)], vec![Vec4::new(1.0, 0.0, 0.0, 0.0), Vec4::ZERO]);
    let cam = Camera { eye: Vec3::new(0.0, 0.0, 2.0), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 30.0, width: 64, height: 64 };
    let f = draw(&parts, &cam, &bare_view(0.1, Some(1.0))).unwrap();
    let c = f.pixel(32, 32);
    assert!(c[0] > c[2], "centre pixel {c:?} should be the red (near) sphere, not the blue one");
}

#[test]
fn a_block_fills_a_stated_share_of_the_default_view_on_either_engine() {
    let p = Preset::CudaSample.params();
    let gpu = GpuEngine::with_tuning(GpuContext::for_tests().unwrap(), Tuning::default()).unwrap();
    let cpu = particle_sim_core::cpu::CpuEngine::new();
    let cam = Camera::default_for(&p, 320, 240);
    let mut frames = Vec::new();
    for engine in [Box::new(gpu) as Box<dyn particle_sim_core::engine::Engine>, Box::new(cpu)] {
        let mut sim = Simulation::new(engine, p, 4096, Default::default(), 1).unwrap();
        let f = sim.render(&cam, Coloring::BySpeed).unwrap();
        let lit =
            (0..240).flat_map(|y| (0..320).map(move |x| (x, y))).filter(|&(x, y)| f.is_lit(x, y, 10)).count() as f64 / (320.0 * 240.0);
        // A 16^3 block of 1/64-radius spheres in the corner of the box, seen from 1.25 box
        // diagonals: a few percent of the frame, plus the box outline.
        assert!((0.005..0.25).contains(&lit), "{}: lit fraction {lit}", sim.backend_name());
        frames.push(f.rgb);
    }
    // The same particles drawn from the GPU's buffers and from host memory.
    assert_eq!(frames[0], frames[1], "the engines' frames of the same state differ");
}

#[test]
fn bad_sizes_are_clear_errors() {
    let p = Preset::CudaSample.params();
    let one = Particles::new(vec![Vec4::ZERO], vec![Vec4::ZERO]);
    let max = GpuContext::for_tests().unwrap().limits.max_texture_dimension_2d;
    for (w, h) in [(0, 10), (10, 0), (max + 1, 10)] {
        let cam = Camera { width: w, height: h, ..Camera::default_for(&p, 10, 10) };
        let err = draw(&one, &cam, &bare_view(0.1, None)).unwrap_err().to_string();
        assert!(err.contains("image") && err.contains(&max.to_string()), "{err}");
    }
    let cam = Camera { eye: Vec3::ZERO, target: Vec3::ZERO, ..Camera::default_for(&p, 10, 10) };
    assert!(draw(&one, &cam, &bare_view(0.1, None)).is_err());
}

/// The world point of pixel (u, v) at depth `d` (REP 118: z in the optical frame), back through
/// the camera's K: what `depth/points` does with a depth image.
fn back_project(cam: &Camera, u: f64, v: f64, d: f64) -> Vec3 {
    let (fx, fy, cx, cy) = cam.intrinsics();
    let forward = (cam.target - cam.eye).normalize();
    let right = forward.cross(cam.up).normalize();
    let down = forward.cross(right);
    let (x, y) = ((u - cx) * d / fx, (v - cy) * d / fy);
    cam.eye + right * x as f32 + down * y as f32 + forward * d as f32
}

#[test]
fn the_floor_seen_straight_down_is_at_the_camera_height_in_every_floor_pixel() {
    let p = Preset::Default.params();
    let h = 1.3;
    let cam =
        Camera { eye: Vec3::new(0.1, -0.05, h), target: Vec3::new(0.1, -0.05, 0.0), up: Vec3::Y, fov_y_deg: 50.0, width: 96, height: 72 };
    let none = Particles::new(vec![], vec![]);
    let f =
        draw(&none, &cam, &SceneView { radius: p.particle_radius, world: Some((p.world_min, p.world_max)), color_by_speed: None }).unwrap();
    let mut floor = 0;
    for v in 0..72 {
        for u in 0..96 {
            // Where this pixel's ray meets z = 0, a little inside the walls.
            let q = back_project(&cam, u as f64, v as f64, h as f64);
            if (q.truncate().abs() - p.world_max.truncate()).max_element() < -0.01 {
                let d = f.depth_at(u, v);
                assert!((d - h).abs() < 1e-3, "pixel {u},{v}: depth {d}, floor at {h}");
                floor += 1;
            }
        }
    }
    assert!(floor > 2000, "{floor} floor pixels");
}

#[test]
fn a_particle_is_where_k_puts_it_at_its_distance_less_its_radius_and_depth_is_its_surface() {
    // One particle on the optical axis, others off it; no box. The axis pixel's depth is the
    // distance less the radius; every pixel with a depth back-projects onto a particle's surface.
    let r = 0.05;
    let cam =
        Camera { eye: Vec3::new(0.2, -1.5, 0.9), target: Vec3::new(0.0, 0.0, 0.3), up: Vec3::Z, fov_y_deg: 40.0, width: 160, height: 120 };
    let axis = (cam.target - cam.eye).normalize();
    let on_axis = cam.eye + axis * 1.4;
    let centers = [on_axis, on_axis + Vec3::new(0.25, 0.1, 0.12), on_axis + Vec3::new(-0.3, 0.4, -0.1)];
    let parts = Particles::new(centers.iter().map(|c| c.extend(0.0)).collect(), vec![Vec4::ZERO; 3]);
    let f = draw(&parts, &cam, &bare_view(r, None)).unwrap();
    for (k, c) in centers.iter().enumerate() {
        let (u, v, z) = cam.pixel_of(*c).unwrap();
        let (pu, pv) = (u.round() as u32, v.round() as u32);
        assert!(f.is_lit(pu, pv, 10), "particle {k} not at the pixel K projects it to ({u:.1}, {v:.1})");
        let d = f.depth_at(pu, pv) as f64;
        assert!(d < z && d > z - 1.5 * r as f64, "particle {k}: depth {d} vs centre z {z}");
    }
    let (u, v, z) = cam.pixel_of(on_axis).unwrap();
    let d = f.depth_at(u.round() as u32, v.round() as u32) as f64;
    assert!((d - (1.4 - r as f64)).abs() < 1e-3 && (z - 1.4).abs() < 1e-5, "on the axis: depth {d}, expected {}", 1.4 - r);
    let mut surface = 0;
    for v in 0..120 {
        for u in 0..160 {
            let d = f.depth_at(u, v);
            if d.is_nan() {
                continue;
            }
            let q = back_project(&cam, u as f64, v as f64, d as f64);
            let off = centers.iter().map(|c| (q.distance(*c) - r).abs()).fold(f32::MAX, f32::min);
            assert!(off < 1e-3, "pixel {u},{v} back-projects {off} m off every surface");
            surface += 1;
        }
    }
    assert!(surface > 100, "{surface} pixels on the particles");
    assert!(f.depth_at(0, 0).is_nan(), "a ray that meets nothing has no depth");
    // The registered cloud (`depth/points`) is the same back-projection, in the optical frame:
    // turned into the world it lies on the particles' surfaces, NaN where there is no depth.
    let cloud = f.registered_points(&cam);
    let forward = (cam.target - cam.eye).normalize();
    let right = forward.cross(cam.up).normalize();
    let down = forward.cross(right);
    let (mut on, mut none) = (0, 0);
    for (i, p) in cloud.chunks_exact(16).enumerate() {
        let v = |k: usize| f32::from_le_bytes([p[4 * k], p[4 * k + 1], p[4 * k + 2], p[4 * k + 3]]);
        let (x, y, z) = (v(0), v(1), v(2));
        if f.depth[i].is_nan() {
            assert!(x.is_nan() && y.is_nan() && z.is_nan());
            none += 1;
            continue;
        }
        let q = cam.eye + right * x + down * y + forward * z;
        let off = centers.iter().map(|c| (q.distance(*c) - r).abs()).fold(f32::MAX, f32::min);
        assert!(off < 1e-3, "point {i} is {off} m off every surface");
        let rgb = v(3).to_bits();
        assert_eq!([(rgb >> 16) as u8, (rgb >> 8) as u8, rgb as u8], f.pixel(i as u32 % 160, i as u32 / 160), "point {i}'s colour");
        on += 1;
    }
    assert_eq!((on, on + none), (surface, 160 * 120));
}

#[test]
fn both_engines_render_the_same_depth() {
    let p = Preset::Default.params();
    let cam =
        Camera { eye: Vec3::new(0.9, -1.3, 1.0), target: Vec3::new(0.0, 0.0, 0.2), up: Vec3::Z, fov_y_deg: 45.0, width: 120, height: 90 };
    let gpu = GpuEngine::with_tuning(GpuContext::for_tests().unwrap(), Tuning::default()).unwrap();
    let mut depths = Vec::new();
    for engine in [Box::new(gpu) as Box<dyn particle_sim_core::engine::Engine>, Box::new(particle_sim_core::cpu::CpuEngine::new())] {
        let mut sim = Simulation::new(engine, p, 2048, Default::default(), 1).unwrap();
        let f = sim.render(&cam, Coloring::BySpeed).unwrap();
        assert!(f.depth.iter().filter(|d| d.is_finite()).count() > 1000);
        depths.push(f.depth);
    }
    let same = depths[0].iter().zip(&depths[1]).all(|(a, b)| a == b || (a.is_nan() && b.is_nan()));
    assert!(same, "the GPU engine's depth and the CPU engine's renderer's differ");
}
