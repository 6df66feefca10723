//! The cloud's pack stage on the GPU (Mesa lavapipe in CI) against its CPU twin on the same
//! state: every field set, the whole cloud and subsets, the caller's head and tail around the payload
//! (the message's header, which holds the stamp), and a non-finite particle refused.

use glam::{Vec3, Vec4};

use particle_sim_core::cpu::{pack, CpuEngine};
use particle_sim_core::engine::Engine;
use particle_sim_core::gpu::context::GpuContext;
use particle_sim_core::gpu::engine::GpuEngine;
use particle_sim_core::grid::{GridConfig, GridStrategy};
use particle_sim_core::params::Preset;
use particle_sim_core::particles::Particles;
use particle_sim_core::pointcloud::{colormap, CloudRequest, PackedCloud};
use particle_sim_core::sim::{GridOptions, Simulation};
use particle_sim_core::stages::Tuning;

const N: u32 = 5000;

fn gpu() -> GpuEngine {
    let ctx = GpuContext::for_tests().expect("a wgpu adapter: CI installs Mesa lavapipe (mesa-vulkan-drivers)");
    GpuEngine::with_tuning(ctx, Tuning::default()).unwrap()
}

/// A falling block with speeds spread from 0 up (so `rgb` uses the whole map).
fn state() -> Particles {
    let mut p = Preset::CudaSample.params();
    p.collider_center = Vec3::new(-0.75, -0.95, -0.75);
    let mut sim = Simulation::new(Box::new(CpuEngine::new()), p, N, GridOptions::default(), 5).unwrap();
    sim.step(120).unwrap();
    sim.snapshot().unwrap().by_id()
}

fn loaded(strategy: GridStrategy, particles: &Particles) -> GpuEngine {
    let p = Preset::CudaSample.params();
    let mut g = gpu();
    g.load(&GridConfig::new(&p, N, strategy, 8), particles).unwrap();
    g.step(&particle_sim_core::bodies::Bodies::default().uniforms(&p, &GridConfig::new(&p, N, strategy, 8), N), 3).unwrap();
    g
}

fn wait(g: &mut GpuEngine) -> Result<PackedCloud, particle_sim_core::error::SimError> {
    let t0 = std::time::Instant::now();
    loop {
        if let Some(c) = g.poll_cloud().transpose() {
            return c;
        }
        assert!(t0.elapsed().as_secs() < 30, "the cloud never came back");
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

fn words(bytes: &[u8]) -> Vec<u32> {
    bytes.chunks_exact(4).map(|w| u32::from_le_bytes(w.try_into().unwrap())).collect()
}

/// The GPU's cloud against the CPU twin's of the same state: x y z and velocity bit for bit,
/// speed within 2 ulp-ish (the GPU's length), each rgb channel within 1.
fn assert_same(gpu: &PackedCloud, cpu: &PackedCloud, what: &str) {
    assert_eq!((gpu.width, gpu.point_step(), gpu.buffer.len()), (cpu.width, cpu.point_step(), cpu.buffer.len()), "{what}");
    let f = gpu.fields;
    let step = gpu.point_step() as usize / 4;
    let (g, c) = (words(gpu.payload()), words(cpu.payload()));
    for (k, (gp, cp)) in g.chunks_exact(step).zip(c.chunks_exact(step)).enumerate() {
        assert_eq!(gp[..3], cp[..3], "{what}: point {k} xyz");
        let mut w = 3;
        if f.speed {
            let (a, b) = (f32::from_bits(gp[w]), f32::from_bits(cp[w]));
            assert!((a - b).abs() <= 1e-6 * b.max(1.0), "{what}: point {k} speed {a} vs {b}");
            w += 1;
        }
        if f.rgb {
            for shift in [16, 8, 0] {
                let (a, b) = ((gp[w] >> shift) & 255, (cp[w] >> shift) & 255);
                assert!(a.abs_diff(b) <= 1, "{what}: point {k} rgb {:06x} vs {:06x}", gp[w], cp[w]);
            }
            assert_eq!(gp[w] >> 24, 0, "{what}: 0x00RRGGBB");
            w += 1;
        }
        if f.velocity {
            assert_eq!(gp[w..w + 3], cp[w..w + 3], "{what}: point {k} velocity");
        }
    }
    assert_eq!(gpu.payload, cpu.payload, "{what}");
}

#[test]
fn the_gpu_packs_what_the_cpu_twin_packs() {
    let particles = state();
    for strategy in [GridStrategy::Sort, GridStrategy::Atomic] {
        let mut g = loaded(strategy, &particles);
        let snap = g.snapshot((3, 0.0)).unwrap();
        for fields in ["", "speed", "rgb", "velocity", "speed,rgb,velocity", "radius", "velocity,spin,radius"] {
            for max_points in [0, N as usize, 1234, 1] {
                // A head of 37 bytes (a message's header, its stamp inside) and a tail.
                let head: Vec<u8> = (0..37).collect();
                // A reused buffer of another size, filled with junk: written over where it counts.
                let buffer = vec![0xAB; 100 + max_points];
                let req =
                    CloudRequest { fields: fields.parse().unwrap(), max_points, head: head.clone(), tail: vec![1], buffer, radius: 0.02 };
                assert!(g.request_cloud(req.clone(), (3, 0.25)).unwrap());
                let got = wait(&mut g).unwrap();
                let what = format!("{strategy:?} fields '{fields}' max {max_points}");
                assert_eq!((got.fields, got.step, got.sim_time), (req.fields, 3, 0.25), "{what}: what was asked comes back");
                assert_eq!((&got.buffer[..37], got.buffer.last()), (&head[..], Some(&1)), "{what}: the head and tail around the payload");
                let want = pack::pack(
                    (&snap.particles.pos, &snap.particles.vel, &snap.particles.spin),
                    &snap.ids,
                    CloudRequest { buffer: Vec::new(), ..req },
                    (3, 0.25),
                )
                .unwrap();
                assert_same(&got, &want, &what);
            }
        }
    }
    assert_eq!(colormap(0.5) >> 24, 0);
}

#[test]
fn two_clouds_on_their_way_then_a_refusal_and_a_load_forgets_them() {
    let particles = state();
    let mut g = loaded(GridStrategy::Sort, &particles);
    let req = CloudRequest::default();
    assert!(g.request_cloud(req.clone(), (1, 0.0)).unwrap());
    assert!(g.request_cloud(req.clone(), (2, 0.0)).unwrap());
    assert!(!g.request_cloud(req.clone(), (3, 0.0)).unwrap(), "two in flight at most");
    assert_eq!(wait(&mut g).unwrap().step, 1, "oldest first");
    assert_eq!(wait(&mut g).unwrap().step, 2);
    assert!(g.request_cloud(req, (4, 0.0)).unwrap());
    let p = Preset::CudaSample.params();
    g.load(&GridConfig::new(&p, N, GridStrategy::Sort, 8), &particles).unwrap();
    g.sync().unwrap();
    assert!(g.poll_cloud().unwrap().is_none(), "a cloud of the state before the load is not delivered");
}

#[test]
fn a_non_finite_value_that_would_be_published_is_refused_on_the_gpu_as_on_the_cpu() {
    // Particle 4321's velocity is NaN, 777's position infinite in the second state.
    let mut bad_vel = state();
    bad_vel.vel[4321] = Vec4::new(0.0, f32::NAN, 0.0, 0.0);
    let mut bad_pos = bad_vel.clone();
    bad_pos.pos[777].x = f32::INFINITY;
    let p = Preset::CudaSample.params();
    let grid = GridConfig::new(&p, N, GridStrategy::Sort, 8);
    for (particles, fields, refused) in
        [(&bad_vel, "", None), (&bad_vel, "rgb", Some(4321)), (&bad_vel, "speed", Some(4321)), (&bad_pos, "", Some(777))]
    {
        let (mut g, mut c) = (gpu(), CpuEngine::new());
        g.load(&grid, particles).unwrap();
        c.load(&grid, particles).unwrap();
        let req = CloudRequest { fields: fields.parse().unwrap(), ..Default::default() };
        assert!(g.request_cloud(req.clone(), (0, 0.0)).unwrap());
        assert!(c.request_cloud(req, (0, 0.0)).unwrap());
        let (gpu, cpu) = (wait(&mut g), c.poll_cloud().transpose().unwrap());
        for (engine, got) in [("gpu", gpu), ("cpu", cpu)] {
            match refused {
                None => assert!(got.is_ok(), "{engine} '{fields}': the velocity is not published: {got:?}"),
                Some(k) => {
                    let e = got.unwrap_err().to_string();
                    assert!(e.contains(&format!("particle {k} has a non-finite")), "{engine} '{fields}': {e}");
                }
            }
        }
    }
}
