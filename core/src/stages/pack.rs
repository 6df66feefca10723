/*!
Rust side of `shaders/pack.wgsl`: the cloud's payload packed on the GPU, so only the bytes of
the message (12-32 a point) cross the bus, not the 32 of the state. Not a step stage: it runs
when a cloud is asked for ([`crate::gpu::cloud`]).
*/

use crate::error::SimError;
use crate::gpu::context::GpuContext;
use crate::gpu::resources::{self, slot, Bind, GpuVec, Table};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::layout::PackUniforms;
use crate::pointcloud::{self, CloudFields};
use crate::stages::State;

/// `NO_POINT` of the shader: a particle not in the subset.
const NO_POINT: u32 = u32::MAX;

/// The two entry points.
pub struct PackStage {
    max_speed: wgpu::ComputePipeline,
    points: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
}

/// The stage's buffers: uniforms, the payload, the status words, and the subset table of the
/// (particles, points) it was built for.
pub struct PackBuffers {
    uniforms: wgpu::Buffer,
    /// The payload, `width * words` words.
    pub cloud: GpuVec<u32>,
    /// The largest speed's bits, the first non-finite slot.
    pub status: GpuVec<u32>,
    point_of: GpuVec<u32>,
    table: (usize, usize),
}

impl PackBuffers {
    /// Buffers for clouds of `width` of `n` particles at `step` bytes a point: these, grown
    /// or rebuilt where they do not fit (sizes checked against the device first).
    pub fn fit(this: Option<Self>, ctx: &GpuContext, n: usize, width: usize, step: u32) -> Result<Self, SimError> {
        let words = width as u64 * step as u64 / 4;
        let mut b = match this {
            Some(b) => b,
            None => Self {
                uniforms: ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("pack uniforms"),
                    size: std::mem::size_of::<PackUniforms>() as u64,
                    usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                cloud: GpuVec::new(ctx, "cloud payload", words)?,
                status: GpuVec::new(ctx, "cloud status", 2)?,
                point_of: GpuVec::new(ctx, "cloud subset", 1)?,
                table: (0, 0),
            },
        };
        if b.cloud.len < words {
            b.cloud = GpuVec::new(ctx, "cloud payload", words)?;
        }
        if width < n && b.table != (n, width) {
            let mut point_of = vec![NO_POINT; n];
            for k in 0..width {
                point_of[pointcloud::subset_id(k, n, width)] = k as u32;
            }
            b.point_of = GpuVec::new(ctx, "cloud subset", n as u64)?;
            b.point_of.write(ctx, 0, &point_of);
            b.table = (n, width);
        }
        Ok(b)
    }
}

/// The shader's field bits.
fn field_bits(f: CloudFields) -> u32 {
    f.speed as u32 | (f.rgb as u32) << 1 | (f.velocity as u32) << 2 | (f.spin as u32) << 3 | (f.radius as u32) << 4
}

/// The pack stage's bindings (its largest-speed pass and its points pass).
pub const TABLES: &[Table] = &[Table {
    entries: &["max_speed", "pack_points"],
    slots: &[
        slot(1, "pos", Bind::Read),
        slot(2, "vel", Bind::Read),
        slot(20, "pk", Bind::Uniform),
        slot(21, "cloud", Bind::ReadWrite),
        slot(22, "status", Bind::ReadWrite),
        slot(23, "point_of", Bind::Read),
        slot(24, "spin", Bind::Read),
    ],
}];

impl PackStage {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device, loop_bounds: bool) -> Self {
        let m = shaders::module(device, "pack", loop_bounds);
        let bgl = TABLES[0].layout(device);
        Self {
            max_speed: resources::pipeline(device, &m, "max_speed", &bgl),
            points: resources::pipeline(device, &m, "pack_points", &bgl),
            bgl,
        }
    }

    /// Records the pack of the particles of `sim` in its state `s` into `b.cloud`, `width`
    /// points with `fields` (`radius`: a particle's without a spin of its own); writes the
    /// uniforms and the status words first.
    #[allow(clippy::too_many_arguments)]
    pub fn encode(
        &self,
        ctx: &GpuContext,
        enc: &mut wgpu::CommandEncoder,
        (sim, s): (&SimBuffers, State),
        b: &PackBuffers,
        width: usize,
        fields: CloudFields,
        radius: f32,
    ) {
        let n = sim.n as usize;
        let spins = sim.granular.as_ref().filter(|_| sim.granular_law).map(|g| &g.spin[s.0]);
        let u = PackUniforms {
            n: n as u32,
            words: pointcloud::point_step(fields) / 4,
            fields: field_bits(fields),
            subset: (width < n) as u32,
            radius,
            spins: spins.is_some() as u32,
            _pad0: 0,
            _pad1: 0,
        };
        ctx.queue.write_buffer(&b.uniforms, 0, bytemuck::bytes_of(&u));
        b.status.write(ctx, 0, &[0, u32::MAX]);
        // Without spins the binding is a placeholder of the right type, never read.
        let spin = spins.unwrap_or(&sim.pos[s.0]).bind();
        let resources = [
            sim.pos[s.0].bind(),
            sim.vel[s.0].bind(),
            b.uniforms.as_entire_binding(),
            b.cloud.bind(),
            b.status.bind(),
            b.point_of.bind(),
            spin,
        ];
        let bg = TABLES[0].bind(&ctx.device, &self.bgl, &resources);
        let (x, y) = resources::groups(n as u64, 256);
        let mut pass = enc.begin_compute_pass(&Default::default());
        pass.set_bind_group(0, &bg, &[]);
        if fields.rgb {
            pass.set_pipeline(&self.max_speed);
            pass.dispatch_workgroups(x, y, 1);
        }
        pass.set_pipeline(&self.points);
        pass.dispatch_workgroups(x, y, 1);
    }
}
