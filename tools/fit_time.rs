//! Host time of one grid fit (the refit's work: `grid::fit_points` and `GridConfig::fitted`) on a
//! sample of `sim::REFIT_SAMPLE` particles spread over the lower 3 m of the bench's 1M, 4M and
//! 16M boxes, moving at up to 0.05 m/s in each axis.
//! docs/journal.md quotes it, `bench/results/probes/fit_time.txt`:
//!     cargo run --release -p particle_sim_tools --bin fit_time
use particle_sim::grid::{GridConfig, GridStrategy};

fn main() {
    for (n, half) in [(1u32 << 20, 4.0f32), (1 << 22, 6.35), (1 << 24, 10.08)] {
        let mut p = particle_sim::params::Preset::CudaSample.params();
        p.world_min = glam::Vec3::splat(-half);
        p.world_max = glam::Vec3::splat(half);
        let mut s = 12345u32;
        let mut r = || {
            s = s.wrapping_mul(1664525).wrapping_add(1013904223);
            (s >> 8) as f32 / (1u32 << 24) as f32
        };
        let pos: Vec<glam::Vec4> = (0..particle_sim::grid::REFIT_SAMPLE)
            .map(|_| glam::Vec4::new(-half + 2.0 * half * r(), -half + 3.0 * r(), -half + 2.0 * half * r(), 0.0))
            .collect();
        let t = std::time::Instant::now();
        let runs = 10;
        let mut g = GridConfig::new(&p, n, GridStrategy::Sort, 8);
        for _ in 0..runs {
            g = GridConfig::fitted(&p, n, GridStrategy::Sort, 8, &pos);
        }
        println!(
            "{n} particles: fitted {:?} in {:.2} ms (mean of {runs})",
            g.size.to_array(),
            t.elapsed().as_secs_f64() * 1e3 / runs as f64
        );
    }
}
