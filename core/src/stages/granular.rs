/*!
Rust side of `shaders/granular.wgsl`: the granular laws' scatter of the spins and contact slots
(beside reorder) and their collide + integrate, on the sorted grid. Their buffers
([`GranularBuffers`]) are made on the first granular step: the seed's law never pays for them.
*/

use glam::Vec4;

use crate::error::SimError;
use crate::gpu::context::GpuContext;
use crate::gpu::resources::{self, slot, Bind, Slot, Table};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::layout::{ContactSlot, CONTACT_SLOTS};
use crate::stages::Tuning;

/// What both entry points bind: the state read, the cells, the spins and slots written.
const SCATTER: [Slot; 8] = [
    slot(0, "params", Bind::Uniform),
    slot(1, "pos", Bind::Read),
    slot(2, "vel", Bind::Read),
    slot(3, "spin", Bind::Read),
    slot(4, "history", Bind::Read),
    slot(5, "cell_start", Bind::Read),
    slot(6, "spin_out", Bind::ReadWrite),
    slot(7, "history_out", Bind::ReadWrite),
];

/// The stage's bindings: the scatter, and the collide.
pub const TABLES: &[Table] = &[
    Table { entries: &["scatter"], slots: &SCATTER },
    Table {
        entries: &["collide_granular"],
        slots: &[
            SCATTER[0],
            SCATTER[1],
            SCATTER[2],
            SCATTER[3],
            SCATTER[4],
            SCATTER[5],
            SCATTER[6],
            SCATTER[7],
            slot(8, "pos_out", Bind::ReadWrite),
            slot(9, "vel_out", Bind::ReadWrite),
            slot(10, "contact_overflow", Bind::ReadWrite),
            slot(12, "spheres", Bind::Read),
            slot(13, "broad", Bind::Read),
        ],
    },
];

/// The granular laws' state beside the particles': spins (angular velocity, radius) and
/// contact slots, ping-pong as the positions, and the count of contacts without a slot.
pub struct GranularBuffers {
    /// Angular velocities and radii.
    pub spin: [resources::GpuVec<Vec4>; 2],
    /// [`CONTACT_SLOTS`] slots per particle, slot-major (`slot_at` in `common.wgsl`: a warp's
    /// neighbouring particles touch neighbouring slots; the CPU keeps each particle's together).
    pub history: [resources::GpuVec<ContactSlot>; 2],
    /// Contacts that found no slot, summed over the steps.
    pub overflow: resources::GpuVec<u32>,
}

impl GranularBuffers {
    /// Bytes per particle.
    pub const BYTES_PER_PARTICLE: u64 = 2 * (16 + 16 * CONTACT_SLOTS as u64);

    /// For `spins` (storage order, state `s`), no contacts.
    pub fn new(ctx: &GpuContext, spins: &[Vec4], s: usize) -> Result<Self, SimError> {
        let n = spins.len() as u64;
        let b = Self {
            spin: [resources::GpuVec::new(ctx, "spin", n)?, resources::GpuVec::new(ctx, "spin", n)?],
            history: [
                resources::GpuVec::new(ctx, "contact slots", n * CONTACT_SLOTS as u64)?,
                resources::GpuVec::new(ctx, "contact slots", n * CONTACT_SLOTS as u64)?,
            ],
            overflow: resources::GpuVec::new(ctx, "contact overflow", 1)?,
        };
        b.spin[s].write(ctx, 0, spins);
        Ok(b)
    }

    /// The most particles whose slots one storage buffer holds (the largest of these buffers).
    pub fn capacity(ctx: &GpuContext) -> crate::engine::Capacity {
        let per = (CONTACT_SLOTS * std::mem::size_of::<ContactSlot>()) as u64;
        let why = format!("{} bytes per storage buffer on {}, {per} bytes of contact slots a particle", ctx.max_binding(), ctx.info.name);
        crate::engine::Capacity { max: ctx.max_binding() / per, why }
    }

    /// Particles `start..` of state `s` (of `n`) written anew: no spin (their slot's radius kept
    /// unless given), no contacts.
    pub fn write(&self, ctx: &GpuContext, s: usize, start: usize, particles: &crate::particles::Particles, n: u32) -> Result<(), SimError> {
        let old = self.spin[s].read_range(ctx, start as u64, particles.len() as u64)?;
        let spins: Vec<Vec4> = old.iter().enumerate().map(|(i, w)| particles.spin_of(i, w.w)).collect();
        self.spin[s].write(ctx, start as u64, &spins);
        // (Slot-major: each slot's rows apart.)
        let none = vec![ContactSlot::default(); particles.len()];
        for slot in 0..CONTACT_SLOTS as u64 {
            self.history[s].write(ctx, slot * n as u64 + start as u64, &none);
        }
        Ok(())
    }
}

/// Bind groups by state: the scatter of state `i` into `1 - i`, the collide of `1 - i` into `i`.
pub struct GranularBindings {
    scatter: [wgpu::BindGroup; 2],
    collide: [wgpu::BindGroup; 2],
}

/// The stage.
pub struct Granular {
    scatter: wgpu::ComputePipeline,
    collide: wgpu::ComputePipeline,
    scatter_bgl: wgpu::BindGroupLayout,
    collide_bgl: wgpu::BindGroupLayout,
}

impl Granular {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device, tuning: &Tuning) -> Self {
        let m = shaders::module(device, "granular", tuning.loop_bounds);
        let (scatter_bgl, collide_bgl) = (TABLES[0].layout(device), TABLES[1].layout(device));
        Self {
            scatter: resources::pipeline(device, &m, "scatter", &scatter_bgl),
            collide: resources::pipeline(device, &m, "collide_granular", &collide_bgl),
            scatter_bgl,
            collide_bgl,
        }
    }

    /// Bind groups for these buffers.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers, g: &GranularBuffers) -> GranularBindings {
        let scatter = [0, 1].map(|i| {
            let r = [b.uniforms(), b.pos[i].bind(), b.vel[i].bind(), g.spin[i].bind(), g.history[i].bind(), b.starts.bind()];
            let all: Vec<_> = r.into_iter().chain([g.spin[1 - i].bind(), g.history[1 - i].bind()]).collect();
            TABLES[0].bind(device, &self.scatter_bgl, &all)
        });
        let collide = [0, 1].map(|i| {
            let s = 1 - i;
            let all = [
                b.uniforms(),
                b.pos[s].bind(),
                b.vel[s].bind(),
                g.spin[s].bind(),
                g.history[s].bind(),
                b.starts.bind(),
                g.spin[i].bind(),
                g.history[i].bind(),
                b.pos[i].bind(),
                b.vel[i].bind(),
                g.overflow.bind(),
                b.bodies.spheres.bind(),
                b.bodies.broad.bind(),
            ];
            TABLES[1].bind(device, &self.collide_bgl, &all)
        });
        GranularBindings { scatter, collide }
    }

    /// Records the scatter of state `i`.
    pub fn encode_scatter(&self, pass: &mut wgpu::ComputePass, g: &GranularBindings, i: usize, n: u32) {
        pass.set_pipeline(&self.scatter);
        pass.set_bind_group(0, &g.scatter[i], &[]);
        let (x, y) = resources::groups(n as u64, 256);
        pass.dispatch_workgroups(x, y, 1);
    }

    /// Records the collide back into state `i`.
    pub fn encode_collide(&self, pass: &mut wgpu::ComputePass, g: &GranularBindings, i: usize, n: u32) {
        pass.set_pipeline(&self.collide);
        pass.set_bind_group(0, &g.collide[i], &[]);
        let (x, y) = resources::groups(n as u64, 64);
        pass.dispatch_workgroups(x, y, 1);
    }
}
