/*!
Rust side of `shaders/wrench.wgsl`: each collider sphere's force and torque (a workgroup per
sphere over the particles of the grid cells it reaches, a thread each), then each link's
impulse. Runs after collide, on the state collide read, in steps with any collider sphere.
*/

use crate::gpu::resources::{self, slot, Bind, Slot, Table};
use crate::gpu::shaders;
use crate::gpu::state::SimBuffers;
use crate::grid::GridStrategy;
use crate::layout::MAX_LINKS;
use crate::stages::Tuning;

/// Threads per workgroup (`WG_WRENCH` in the shader).
const WG_WRENCH: u64 = 256;

/// The wrench stage.
pub struct WrenchStage {
    sorted: wgpu::ComputePipeline,
    slots: wgpu::ComputePipeline,
    sorted_links: wgpu::ComputePipeline,
    slots_links: wgpu::ComputePipeline,
    sorted_bgl: wgpu::BindGroupLayout,
    slots_bgl: wgpu::BindGroupLayout,
    granular: wgpu::ComputePipeline,
    granular_links: wgpu::ComputePipeline,
    granular_bgl: wgpu::BindGroupLayout,
}

/// The buffers every entry point binds, besides the grid's.
const COMMON: [Slot; 7] = [
    slot(0, "params", Bind::Uniform),
    slot(1, "pos", Bind::Read),
    slot(2, "vel", Bind::Read),
    slot(12, "spheres", Bind::Read),
    slot(14, "links", Bind::Read),
    slot(15, "sphere_sums", Bind::ReadWrite),
    slot(16, "link_acc", Bind::ReadWrite),
];

/// The wrench stage's bindings: each grid's sphere pass with the link pass (which binds what
/// the sphere pass does, and reads none of the grid).
pub const TABLES: &[Table] = &[
    Table {
        entries: &["sphere_wrench_sorted", "link_wrench"],
        slots: &[COMMON[0], COMMON[1], COMMON[2], COMMON[3], COMMON[4], COMMON[5], COMMON[6], slot(4, "cell_start", Bind::Read)],
    },
    Table {
        entries: &["sphere_wrench_slots", "link_wrench"],
        slots: &[
            COMMON[0],
            COMMON[1],
            COMMON[2],
            COMMON[3],
            COMMON[4],
            COMMON[5],
            COMMON[6],
            slot(3, "counts", Bind::Read),
            slot(5, "slots", Bind::Read),
        ],
    },
    Table {
        entries: &["sphere_wrench_granular", "link_wrench"],
        slots: &[
            COMMON[0],
            COMMON[1],
            COMMON[2],
            COMMON[3],
            COMMON[4],
            COMMON[5],
            COMMON[6],
            slot(4, "cell_start", Bind::Read),
            slot(17, "spin", Bind::Read),
            slot(18, "history", Bind::Read),
        ],
    },
];
const SORTED: &Table = &TABLES[0];
const SLOTS: &Table = &TABLES[1];
const GRANULAR: &Table = &TABLES[2];

impl WrenchStage {
    /// Compiles the stage.
    pub fn new(device: &wgpu::Device, tuning: &Tuning) -> Self {
        let m = shaders::module(device, "wrench", tuning.loop_bounds);
        let (sorted_bgl, slots_bgl, granular_bgl) = (SORTED.layout(device), SLOTS.layout(device), GRANULAR.layout(device));
        Self {
            granular: resources::pipeline(device, &m, "sphere_wrench_granular", &granular_bgl),
            granular_links: resources::pipeline(device, &m, "link_wrench", &granular_bgl),
            granular_bgl,
            sorted: resources::pipeline(device, &m, "sphere_wrench_sorted", &sorted_bgl),
            slots: resources::pipeline(device, &m, "sphere_wrench_slots", &slots_bgl),
            sorted_links: resources::pipeline(device, &m, "link_wrench", &sorted_bgl),
            slots_links: resources::pipeline(device, &m, "link_wrench", &slots_bgl),
            sorted_bgl,
            slots_bgl,
        }
    }

    /// Bind group reading state `i`, the state collide reads in that binding.
    pub fn bind(&self, device: &wgpu::Device, b: &SimBuffers, i: usize) -> wgpu::BindGroup {
        let bodies = &b.bodies;
        let mut resources = vec![
            b.uniforms(),
            b.pos[i].bind(),
            b.vel[i].bind(),
            bodies.spheres.bind(),
            bodies.links.bind(),
            bodies.sums.bind(),
            bodies.impulses.bind(),
        ];
        match b.grid.strategy {
            GridStrategy::Sort => {
                resources.push(b.starts.bind());
                SORTED.bind(device, &self.sorted_bgl, &resources)
            }
            GridStrategy::Atomic => {
                resources.extend([b.counts.bind(), b.slots.bind()]);
                SLOTS.bind(device, &self.slots_bgl, &resources)
            }
        }
    }

    /// Bind group of the granular laws, reading sorted state `i` and its spins and slots.
    pub fn bind_granular(
        &self,
        device: &wgpu::Device,
        b: &SimBuffers,
        g: &crate::stages::granular::GranularBuffers,
        i: usize,
    ) -> wgpu::BindGroup {
        let bodies = &b.bodies;
        let resources = [
            b.uniforms(),
            b.pos[i].bind(),
            b.vel[i].bind(),
            bodies.spheres.bind(),
            bodies.links.bind(),
            bodies.sums.bind(),
            bodies.impulses.bind(),
            b.starts.bind(),
            g.spin[i].bind(),
            g.history[i].bind(),
        ];
        GRANULAR.bind(device, &self.granular_bgl, &resources)
    }

    /// Records the granular laws' dispatches for `spheres` spheres: the spheres', then (with
    /// `links`; else the entity stage does it) the links'.
    pub fn encode_granular(&self, pass: &mut wgpu::ComputePass, bg: &wgpu::BindGroup, spheres: u32, links: bool) {
        pass.set_bind_group(0, bg, &[]);
        pass.set_pipeline(&self.granular);
        pass.dispatch_workgroups(spheres.max(1), 1, 1);
        if links {
            pass.set_pipeline(&self.granular_links);
            pass.dispatch_workgroups((MAX_LINKS as u64).div_ceil(WG_WRENCH) as u32, 1, 1);
        }
    }

    /// Records the dispatches for `spheres` spheres: the spheres', then (with `links`; else
    /// the entity stage does it) the links'.
    pub fn encode(&self, pass: &mut wgpu::ComputePass, bg: &wgpu::BindGroup, b: &SimBuffers, spheres: u32, links: bool) {
        let (spheres_pipe, links_pipe) = match b.grid.strategy {
            GridStrategy::Sort => (&self.sorted, &self.sorted_links),
            GridStrategy::Atomic => (&self.slots, &self.slots_links),
        };
        pass.set_bind_group(0, bg, &[]);
        pass.set_pipeline(spheres_pipe);
        pass.dispatch_workgroups(spheres.max(1), 1, 1);
        if links {
            pass.set_pipeline(links_pipe);
            pass.dispatch_workgroups((MAX_LINKS as u64).div_ceil(WG_WRENCH) as u32, 1, 1);
        }
    }
}
