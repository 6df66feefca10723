/*!
Rust side of `shaders/stats.wgsl`: the state's statistics reduced on the GPU, at most
[`MAX_GROUPS`] partials and the grid overflow read back (a few kB, where a copy of the state was
32 bytes a particle: 32 MB at 1M). Not a step stage: it runs when the stats are asked for, and its
readback never stalls the steps. CPU twin: [`crate::cpu::stats`].
*/

use crate::error::SimError;
use crate::gpu::context::GpuContext;
use crate::gpu::readback::Slots;
use crate::gpu::resources::{self, slot, Bind, GpuVec, Table};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::layout::StatsPartial;
use crate::stages::State;
use crate::stats::{StateStats, Stats};
use glam::Vec3;

/// Most workgroups (partials): more particles take more turns of each thread's loop.
pub const MAX_GROUPS: u64 = 1024;
/// Threads per workgroup (`WG` in `common.wgsl`).
const WG: u64 = 256;
const PARTIAL_BYTES: u64 = std::mem::size_of::<StatsPartial>() as u64;

/// The stage's bindings.
pub const TABLES: &[Table] = &[Table {
    entries: &["state_stats"],
    slots: &[slot(1, "pos", Bind::Read), slot(2, "vel", Bind::Read), slot(24, "partials", Bind::ReadWrite)],
}];

/// The compiled stage, its partials and the readback slots (each with its particle count and
/// workgroups).
pub struct StatsStage {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
    partials: GpuVec<StatsPartial>,
    slots: Slots<(u64, u64)>,
}

impl StatsStage {
    /// Compiles the stage.
    pub fn new(ctx: &GpuContext, loop_bounds: bool) -> Result<Self, SimError> {
        let m = shaders::module(&ctx.device, "stats", loop_bounds);
        let bgl = TABLES[0].layout(&ctx.device);
        let pipeline = resources::pipeline(&ctx.device, &m, "state_stats", &bgl);
        Ok(Self { pipeline, bgl, partials: GpuVec::new(ctx, "stats partials", MAX_GROUPS)?, slots: Slots::default() })
    }

    /// Reduces state `s` of `b` and starts reading the partials and the grid overflow back;
    /// false while two are on their way.
    pub fn request(&mut self, ctx: &GpuContext, b: &SimBuffers, s: State) -> Result<bool, SimError> {
        let n = b.n as u64;
        let groups = n.div_ceil(WG).clamp(1, MAX_GROUPS);
        let size = groups * PARTIAL_BYTES + 8;
        let Some((k, dst)) = self.slots.free(&ctx.device, size) else { return Ok(false) };
        let bg = TABLES[0].bind(&ctx.device, &self.bgl, &[b.pos[s.0].bind(), b.vel[s.0].bind(), self.partials.bind()]);
        let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("stats") });
        {
            let mut pass = enc.begin_compute_pass(&Default::default());
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bg, &[]);
            pass.dispatch_workgroups(groups as u32, 1, 1);
        }
        enc.copy_buffer_to_buffer(&self.partials.buffer, 0, &dst, 0, groups * PARTIAL_BYTES);
        enc.copy_buffer_to_buffer(&b.overflow.buffer, 0, &dst, groups * PARTIAL_BYTES, 4);
        match &b.granular {
            Some(g) => enc.copy_buffer_to_buffer(&g.overflow.buffer, 0, &dst, groups * PARTIAL_BYTES + 4, 4),
            None => enc.clear_buffer(&dst, groups * PARTIAL_BYTES + 4, Some(4)),
        }
        ctx.queue.submit([enc.finish()]);
        ctx.take_error()?;
        self.slots.start(k, size, (n, groups))?;
        Ok(true)
    }

    /// The oldest finished statistics, if any (call after a `device.poll`).
    pub fn poll(&mut self) -> Result<Option<StateStats>, SimError> {
        self.slots.take(|bytes, (n, groups)| {
            let end = (groups * PARTIAL_BYTES) as usize;
            let partials: Vec<StatsPartial> = bytemuck::pod_collect_to_vec(&bytes[..end]);
            let word = |k: usize| crate::gpu::readback::u32_at(bytes, end + 4 * k);
            StateStats { stats: fold(&partials, n as usize), grid_overflow: word(0), contact_overflow: word(1) }
        })
    }

    /// Forgets what is on its way (a new state was loaded).
    pub fn clear(&mut self) {
        self.slots.clear();
    }
}

/// The statistics of `n` particles from the shader's partials, added up in f64 as the CPU twin
/// adds up the particles.
pub fn fold(partials: &[StatsPartial], n: usize) -> Stats {
    let (mut sum, mut ke, mut bad) = (glam::DVec3::ZERO, 0f64, 0f64);
    let (mut min, mut max) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let mut max_s2 = 0f32;
    for p in partials {
        sum += p.sum.truncate().as_dvec3();
        ke += p.sum.w as f64;
        bad += p.lo.w as f64;
        min = min.min(p.lo.truncate());
        max = max.max(p.hi.truncate());
        max_s2 = max_s2.max(p.hi.w);
    }
    let n = n.max(1) as f64;
    Stats {
        com: (sum / n).as_vec3(),
        min,
        max,
        ke_per_particle: ke / n,
        max_speed: max_s2.sqrt(),
        finite: bad == 0.0 && ke.is_finite() && sum.is_finite(),
    }
}
