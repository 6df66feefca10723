/*!
The GPU engine's clouds: the pack stage ([`crate::stages::pack`]) writes the payload on the GPU,
one copy brings the payload and the status words into a staging buffer, and the host copies the
mapped payload once, into the message's buffer between the request's head and tail.
*/

use crate::error::SimError;
use crate::gpu::context::GpuContext;
use crate::gpu::readback::{self, Slots};
use crate::gpu::state::SimBuffers;
use crate::pointcloud::{self, CloudRequest, NonFinite, PackedCloud};
use crate::stages::pack::{PackBuffers, PackStage};
use crate::stages::State;

/// What comes back with a cloud's bytes: its request, (step, simulated time), points.
type Tag = (CloudRequest, (u64, f64), usize);

/// Status words after the payload in the staging buffer.
const STATUS_BYTES: u64 = 8;

/// The pack stage (compiled on the first cloud), its buffers and the readback slots.
#[derive(Default)]
pub struct Clouds {
    stage: Option<PackStage>,
    bufs: Option<PackBuffers>,
    slots: Slots<Tag>,
}

impl Clouds {
    /// Packs state `s` of `b` as `req` asks and starts its readback; false while two clouds
    /// are on their way.
    pub fn request(
        &mut self,
        ctx: &GpuContext,
        b: &SimBuffers,
        s: State,
        loop_bounds: bool,
        req: CloudRequest,
        tag: (u64, f64),
    ) -> Result<bool, SimError> {
        let n = b.n as usize;
        let width = pointcloud::width(n, req.max_points);
        let step = pointcloud::point_step(req.fields);
        let payload = width as u64 * step as u64;
        let Some((k, dst)) = self.slots.free(&ctx.device, payload + STATUS_BYTES) else { return Ok(false) };
        let bufs = PackBuffers::fit(self.bufs.take(), ctx, n, width, step)?;
        let stage = self.stage.get_or_insert_with(|| PackStage::new(&ctx.device, loop_bounds));
        let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cloud") });
        stage.encode(ctx, &mut enc, (b, s), &bufs, width, req.fields, req.radius);
        if payload > 0 {
            enc.copy_buffer_to_buffer(&bufs.cloud.buffer, 0, &dst, 0, payload);
        }
        enc.copy_buffer_to_buffer(&bufs.status.buffer, 0, &dst, payload, STATUS_BYTES);
        ctx.queue.submit([enc.finish()]);
        self.bufs = Some(bufs);
        ctx.take_error()?;
        self.slots.start(k, payload + STATUS_BYTES, (req, tag, width))?;
        Ok(true)
    }

    /// The oldest finished cloud, copied once into its message's buffer; an error for a
    /// state with a non-finite value.
    pub fn poll(&mut self, ctx: &GpuContext) -> Result<Option<PackedCloud>, SimError> {
        ctx.device.poll(wgpu::PollType::Poll).map_err(|e| SimError::Gpu(e.to_string()))?;
        let cloud = self.slots.take(|bytes, (request, tag, width)| {
            let payload = bytes.len() - STATUS_BYTES as usize;
            let bad = readback::u32_at(bytes, payload + 4);
            if bad != u32::MAX {
                return Err(SimError::State(NonFinite { index: bad as usize }.to_string()));
            }
            PackedCloud::build(request, tag, width, |out| {
                out.copy_from_slice(&bytes[..payload]);
                Ok(())
            })
        })?;
        cloud.transpose()
    }

    /// Forgets the clouds on their way (a new state was loaded).
    pub fn clear(&mut self) {
        self.slots.clear();
        self.bufs = None;
    }
}
