/*!
CPU twin of `shaders/stats.wgsl`: the statistics of a state, added up in f64 where the state is
(the CPU engine's own arrays; [`crate::stats::Stats::of`] of a copy).
*/

use glam::{Vec3, Vec4};

use crate::stats::Stats;

/// The statistics of positions and velocities.
pub fn state_stats(pos: &[Vec4], vel: &[Vec4]) -> Stats {
    let n = pos.len().max(1) as f64;
    let (mut sum, mut ke) = ([0f64; 3], 0f64);
    let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let mut max_speed = 0f32;
    let mut finite = true;
    for (q, v) in pos.iter().zip(vel) {
        let (q, v) = (q.truncate(), v.truncate());
        finite &= q.is_finite() && v.is_finite();
        for a in 0..3 {
            sum[a] += q[a] as f64;
        }
        min = min.min(q);
        max = max.max(q);
        let s2 = v.length_squared();
        ke += 0.5 * s2 as f64;
        max_speed = max_speed.max(s2.sqrt());
    }
    Stats {
        com: Vec3::new((sum[0] / n) as f32, (sum[1] / n) as f32, (sum[2] / n) as f32),
        min,
        max,
        ke_per_particle: ke / n,
        max_speed,
        finite,
    }
}
