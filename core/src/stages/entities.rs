/*!
Rust side of `shaders/entities.wgsl`: the entities' step on the GPU after each particle step
(one workgroup; CPU twin `entities::dynamics`), so that moving entities cost the steps no
round trip to the host: the engine reads their states back once per batch of steps. On the
sorted grid the scan's `scan_cells_entities` runs it too ([`resources()`] is what both bind).
*/

use glam::Vec4;

use crate::entities::table::EntityTable;
use crate::entities::MAX_ENTITIES;
use crate::error::SimError;
use crate::gpu::context::GpuContext;
use crate::gpu::resources::{self, slot, Bind, GpuVec, Slot, Table};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::layout::{EntityBody, EntityLaw, Wrench, MAX_SPHERES};
use crate::stages::Tuning;

/// What the entity step binds, in [`resources()`]'s order (the scan's `scan_cells_entities`
/// binds them after its own).
pub const SLOTS: [Slot; 9] = [
    slot(0, "params", Bind::Uniform),
    slot(12, "spheres", Bind::ReadWrite),
    slot(14, "links", Bind::ReadWrite),
    slot(15, "sphere_sums", Bind::Read),
    slot(16, "link_acc", Bind::ReadWrite),
    slot(24, "bodies", Bind::ReadWrite),
    slot(25, "local_spheres", Bind::Read),
    slot(26, "contact", Bind::ReadWrite),
    slot(27, "law", Bind::Read),
];

/// The entity stage's bindings.
pub const TABLES: &[Table] = &[Table { entries: &["entity_step"], slots: &SLOTS }];

/// The entities' buffers, at their largest size (a few tens of kB).
pub struct EntityBuffers {
    /// The states (`MAX_ENTITIES`).
    pub bodies: GpuVec<EntityBody>,
    /// Per packed sphere, its centre in its link frame and its radius (`MAX_SPHERES`).
    pub local: GpuVec<Vec4>,
    /// Per entity, its contact impulse since the last read.
    pub contact: GpuVec<Wrench>,
    /// The laws and the count.
    pub law: GpuVec<EntityLaw>,
}

impl EntityBuffers {
    /// Allocates them.
    pub fn new(ctx: &GpuContext) -> Result<Self, SimError> {
        Ok(Self {
            bodies: GpuVec::new(ctx, "entity bodies", MAX_ENTITIES as u64)?,
            local: GpuVec::new(ctx, "entity spheres", MAX_SPHERES as u64)?,
            contact: GpuVec::new(ctx, "entity contacts", MAX_ENTITIES as u64)?,
            law: GpuVec::new(ctx, "entity law", 1)?,
        })
    }

    /// Writes `t` (within the buffers' sizes: the simulation's bounds hold them) and clears the
    /// contact sums.
    pub fn write(&self, ctx: &GpuContext, t: &EntityTable) {
        self.bodies.write(ctx, 0, &t.bodies[..t.bodies.len().min(MAX_ENTITIES)]);
        self.local.write(ctx, 0, &t.local[..t.local.len().min(MAX_SPHERES)]);
        self.law.write(ctx, 0, &[t.law]);
        self.contact.write(ctx, 0, &[Wrench::default(); MAX_ENTITIES]);
    }

    /// The first `n` states and contact impulses (the sums cleared in the same submission: no
    /// step falls between), blocking.
    pub fn read(&self, ctx: &GpuContext, n: u64) -> Result<Vec<(EntityBody, Wrench)>, SimError> {
        if n == 0 {
            return Ok(Vec::new());
        }
        let (sb, sc) = (n * std::mem::size_of::<EntityBody>() as u64, n * std::mem::size_of::<Wrench>() as u64);
        let dst = crate::gpu::readback::staging(&ctx.device, sb + sc);
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(&self.bodies.buffer, 0, &dst, 0, sb);
        enc.copy_buffer_to_buffer(&self.contact.buffer, 0, &dst, sb, sc);
        enc.clear_buffer(&self.contact.buffer, 0, None);
        let copied = ctx.queue.submit([enc.finish()]);
        let bytes = resources::map_blocking(ctx, dst, copied)?;
        let bodies: Vec<EntityBody> = bytemuck::pod_collect_to_vec(&bytes[..sb as usize]);
        let contacts: Vec<Wrench> = bytemuck::pod_collect_to_vec(&bytes[sb as usize..]);
        Ok(bodies.into_iter().zip(contacts).collect())
    }
}

/// What the step binds, in [`SLOTS`]' order.
pub fn resources(b: &SimBuffers) -> [wgpu::BindingResource<'_>; 9] {
    let (c, e) = (&b.bodies, &b.entities);
    [
        b.uniforms(),
        c.spheres.bind(),
        c.links.bind(),
        c.sums.bind(),
        c.impulses.bind(),
        e.bodies.bind(),
        e.local.bind(),
        e.contact.bind(),
        e.law.bind(),
    ]
}

/// The entity stage.
pub struct EntityStage {
    pipeline: wgpu::ComputePipeline,
    bgl: wgpu::BindGroupLayout,
}

impl EntityStage {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device, tuning: &Tuning) -> Self {
        let m = shaders::module(device, "entities", tuning.loop_bounds);
        let bgl = TABLES[0].layout(device);
        Self { pipeline: resources::pipeline(device, &m, "entity_step", &bgl), bgl }
    }

    /// Its bind group (no state: it reads and moves the colliders).
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers) -> wgpu::BindGroup {
        TABLES[0].bind(device, &self.bgl, &resources(b))
    }

    /// Records the dispatch: one workgroup, a thread per entity.
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &wgpu::BindGroup) {
        pass.set_bind_group(0, bg, &[]);
        pass.set_pipeline(&self.pipeline);
        pass.dispatch_workgroups(1, 1, 1);
    }
}
