//! Runs the cuda-sample scene of the bench sweep on the GPU engine to a given step, prints the
//! engine's stage times there (timestamp queries, 20 steps), and writes the state for
//! `tools/cuda/collide_probe.cu`, the CUDA twin of the one-thread collide that is timed and
//! profiled on the same particles (BENCHMARKS.md, ninth round):
//!     cargo run --release -p particle_sim_tools --bin state_dump -- N STEP FILE
//! FILE: `PSIMDMP1`, u32 particles, u32 uniform bytes, the `SimUniforms` of that step, then the
//! positions and the velocities (vec4 f32 each) in storage order.
use particle_sim::bench::cuda_scene;
use particle_sim::sim::{BackendChoice, EngineOptions, GridOptions, Simulation};
use std::io::Write;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 4 {
        return Err("usage: state_dump N STEP FILE".into());
    }
    let (n, step): (u32, u32) = (args[1].parse()?, args[2].parse()?);
    let engine = particle_sim::sim::open_engine(&EngineOptions { backend: BackendChoice::Gpu, ..Default::default() })?;
    let mut sim = Simulation::new(engine, cuda_scene(n), n, GridOptions::default(), 42)?;
    sim.step(step)?;
    let u = sim.uniforms();
    let stages = sim.gpu_mut().ok_or("no GPU engine")?.profile_stages(&u, 20)?.unwrap_or_default();
    let snap = sim.snapshot()?;
    println!("n {n} step {step} grid {:?} ({} engine)", sim.grid().size, sim.backend_name());
    for (name, ms) in stages {
        println!("  stage {name}: {:.1} us", ms * 1e3);
    }
    let u = sim.uniforms();
    let mut f = std::io::BufWriter::new(std::fs::File::create(&args[3])?);
    f.write_all(b"PSIMDMP1")?;
    f.write_all(&n.to_le_bytes())?;
    f.write_all(&(std::mem::size_of_val(&u) as u32).to_le_bytes())?;
    f.write_all(bytemuck::bytes_of(&u))?;
    f.write_all(bytemuck::cast_slice(&snap.particles.pos))?;
    f.write_all(bytemuck::cast_slice(&snap.particles.vel))?;
    Ok(())
}
