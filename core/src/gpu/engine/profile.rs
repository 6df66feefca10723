//! The GPU engine's per-stage timing (`bench`'s stage times): a step with each stage in its own
//! pass between timestamps.

use super::GpuEngine;
use crate::error::SimError;
use crate::gpu::resources;
use crate::layout::SimUniforms;
use crate::stages::STAGE_NAMES;

impl GpuEngine {
    /// Runs one profiled step per iteration and returns the mean GPU time of each stage in ms
    /// (None without timestamp queries).
    pub fn profile_stages(&mut self, u: &SimUniforms, iterations: u32) -> Result<Option<Vec<(&'static str, f64)>>, SimError> {
        if !self.ctx.timestamps {
            return Ok(None);
        }
        self.write_uniforms(u)?;
        let count = 2 * STAGE_NAMES.len() as u32;
        let qs =
            self.ctx.device.create_query_set(&wgpu::QuerySetDescriptor { label: Some("stages"), ty: wgpu::QueryType::Timestamp, count });
        let resolve = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timestamps"),
            size: count as u64 * 8,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let period = self.ctx.queue.get_timestamp_period() as f64;
        let mut sums = vec![0.0f64; STAGE_NAMES.len()];
        for _ in 0..iterations {
            let (b, g) = self.loaded()?;
            let mut enc = self.ctx.device.create_command_encoder(&Default::default());
            // Only the stages this step recorded count: the others' queries hold an earlier
            // step's stamps (the hash stage of the first step only, say).
            let (s, ran) = self.pipeline.encode_profiled_step(&mut enc, g, b, self.state, self.hashed, self.measured(u), &qs);
            self.hashed = true;
            enc.resolve_query_set(&qs, 0..count, &resolve, 0);
            self.ctx.queue.submit([enc.finish()]);
            self.state = s;
            let raw = resources::read_buffer(&self.ctx, &resolve, count as u64 * 8)?;
            let t: Vec<u64> = bytemuck::pod_collect_to_vec(&raw);
            for k in ran {
                sums[k] += t[2 * k + 1].saturating_sub(t[2 * k]) as f64 * period * 1e-6;
            }
        }
        Ok(Some(STAGE_NAMES.iter().zip(sums).map(|(n, s)| (*n, s / iterations as f64)).collect()))
    }
}
