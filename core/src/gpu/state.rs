/*!
The simulation's storage buffers on the GPU (the state, separate from the stateless
[`crate::stages::StepPipeline`]).

State is `pos[p]`, `vel[v]` for ping-pong indices [`crate::stages::State`]: the counting sort
scatters into the other buffers and collide (+ integrate) writes the new positions and
velocities back; the atomic grid does not move particles, and collide writes into the other
position and velocity buffers. Each particle's id rides in its position's w and its rank within
its cell (for the next scatter) in its velocity's w, tagged as normal floats
(`shaders/common.wgsl`): [`pack_pos`] and [`unpack_state`] convert.
*/

use glam::Vec4;

use crate::particles::Particles;

use crate::bodies::{Bodies, MAX_BROAD_WORDS};
use crate::error::SimError;
use crate::gpu::context::GpuContext;
use crate::gpu::resources::GpuVec;
use crate::grid::{GridConfig, GridStrategy};
use crate::layout::{Collider, Link, SimUniforms, Wrench, FEW_BLOCKS, MAX_LINKS, MAX_SPHERES, SCAN_BLOCK};

/// One level of the scan of the block totals: `scan_levels[0].sums` are the particles per block
/// of [`SCAN_BLOCK`] cells (counted by the hash), `scan_levels[0].scanned` their exclusive scan
/// when there are more than [`FEW_BLOCKS`] blocks; each level above holds
/// the block totals of the level below and their scan.
pub struct ScanLevel {
    /// Block totals of the level below (level 0: of the cells).
    pub sums: GpuVec<u32>,
    /// Their exclusive scan (unused at the top level, and at level 0 when the blocks are few).
    pub scanned: GpuVec<u32>,
}

/// Every buffer of one simulation.
pub struct SimBuffers {
    /// Particle count.
    pub n: u32,
    /// The grid these buffers are sized for.
    pub grid: GridConfig,
    /// `SimUniforms`.
    pub uniforms: wgpu::Buffer,
    /// Positions (w: particle id), ping-pong.
    pub pos: [GpuVec<Vec4>; 2],
    /// Velocities (w: rank within the cell), ping-pong.
    pub vel: [GpuVec<Vec4>; 2],
    /// Particles per cell.
    pub counts: GpuVec<u32>,
    /// Start of each cell in sorted order, and the sentinel `starts[cells] = n`, so cell `h`
    /// spans `starts[h]..starts[h + 1]`.
    pub starts: GpuVec<u32>,
    /// Atomic grid: `max_per_cell` particle indices per cell.
    pub slots: GpuVec<u32>,
    /// Atomic grid: particles that found their cell full.
    pub overflow: GpuVec<u32>,
    /// The block totals and, for many blocks, the levels of their scan.
    pub scan_levels: Vec<ScanLevel>,
    /// The collider spheres, their links and their wrenches.
    pub bodies: BodyBuffers,
    /// The granular laws' spins and contact slots (made on the first granular step).
    pub granular: Option<crate::stages::granular::GranularBuffers>,
    /// Whether the steps run a granular law (the uniforms' `contact_model`).
    pub granular_law: bool,
    /// The entities the steps move, and their states.
    pub entities: crate::stages::entities::EntityBuffers,
    /// Entities the steps move (0: the entity stage does not run).
    pub entity_count: u32,
}

/// The colliders' buffers, at their largest size (a few hundred kB), so that new bodies are
/// a write, never a new binding.
pub struct BodyBuffers {
    /// Spheres (`MAX_SPHERES`).
    pub spheres: GpuVec<Collider>,
    /// The broad-phase table (`bodies::MAX_BROAD_WORDS`).
    pub broad: GpuVec<u32>,
    /// Links (`MAX_LINKS`).
    pub links: GpuVec<Link>,
    /// Per sphere, its force and torque in the last step.
    pub sums: GpuVec<Wrench>,
    /// Per link, its impulse since the last take.
    pub impulses: GpuVec<Wrench>,
}

impl BodyBuffers {
    fn new(ctx: &GpuContext) -> Result<Self, SimError> {
        Ok(Self {
            spheres: GpuVec::new(ctx, "spheres", MAX_SPHERES as u64)?,
            broad: GpuVec::new(ctx, "broad", MAX_BROAD_WORDS as u64)?,
            links: GpuVec::new(ctx, "links", MAX_LINKS as u64)?,
            sums: GpuVec::new(ctx, "sphere sums", MAX_SPHERES as u64)?,
            impulses: GpuVec::new(ctx, "impulses", MAX_LINKS as u64)?,
        })
    }

    /// Writes `b` (at most the buffers' sizes: [`crate::bodies::check`] holds them).
    pub fn write(&self, ctx: &GpuContext, b: &Bodies) {
        self.spheres.write(ctx, 0, &b.spheres[..b.spheres.len().min(MAX_SPHERES)]);
        self.broad.write(ctx, 0, &b.table[..b.table.len().min(MAX_BROAD_WORDS)]);
        self.links.write(ctx, 0, &b.links[..b.links.len().min(MAX_LINKS)]);
    }
}

impl SimBuffers {
    /// Bytes these buffers need for `n` particles and this grid.
    pub fn bytes_for(n: u64, grid: &GridConfig) -> u64 {
        let cells = grid.num_cells() as u64;
        let slots = if grid.strategy == GridStrategy::Atomic { cells * grid.max_per_cell as u64 } else { 1 };
        n * (2 * 16 + 2 * 16) + cells * 8 + slots * 4 + cells.div_ceil(SCAN_BLOCK) * 8
    }

    /// Allocates for `n` particles.
    pub fn new(ctx: &GpuContext, grid: &GridConfig, n: u32) -> Result<Self, SimError> {
        let n64 = n as u64;
        let uniforms = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("uniforms"),
            size: std::mem::size_of::<SimUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let cells = CellBuffers::new(ctx, grid, n)?;
        Ok(Self {
            n,
            grid: *grid,
            uniforms,
            pos: [GpuVec::new(ctx, "pos", n64)?, GpuVec::new(ctx, "pos", n64)?],
            vel: [GpuVec::new(ctx, "vel", n64)?, GpuVec::new(ctx, "vel", n64)?],
            counts: cells.counts,
            starts: cells.starts,
            slots: cells.slots,
            overflow: GpuVec::new(ctx, "overflow", 1)?,
            scan_levels: cells.scan_levels,
            bodies: BodyBuffers::new(ctx)?,
            granular: None,
            granular_law: false,
            entities: crate::stages::entities::EntityBuffers::new(ctx)?,
            entity_count: 0,
        })
    }

    /// New cell buffers for `grid` (its cells per axis may differ; the same strategy), the
    /// particles kept where they are: a refit to another number of cells costs an allocation,
    /// not a copy of the state through the host. On an error nothing changes.
    pub fn regrid(&mut self, ctx: &GpuContext, grid: &GridConfig) -> Result<(), SimError> {
        let cells = CellBuffers::new(ctx, grid, self.n)?;
        (self.counts, self.starts, self.slots, self.scan_levels) = (cells.counts, cells.starts, cells.slots, cells.scan_levels);
        self.grid = *grid;
        Ok(())
    }

    /// Particles per block of cells, counted by the hash for the scan.
    pub fn block_totals(&self) -> &GpuVec<u32> {
        &self.scan_levels[0].sums
    }

    /// Binding of the uniforms.
    pub fn uniforms(&self) -> wgpu::BindingResource<'_> {
        self.uniforms.as_entire_binding()
    }
}

/// The buffers sized by the grid's cells ([`SimBuffers`] documents them).
struct CellBuffers {
    counts: GpuVec<u32>,
    starts: GpuVec<u32>,
    slots: GpuVec<u32>,
    scan_levels: Vec<ScanLevel>,
}

impl CellBuffers {
    fn new(ctx: &GpuContext, grid: &GridConfig, n: u32) -> Result<Self, SimError> {
        let cells = grid.num_cells() as u64;
        let slots = match grid.strategy {
            GridStrategy::Atomic => cells * grid.max_per_cell as u64,
            GridStrategy::Sort => 1,
        };
        let mut scan_levels = Vec::new();
        let blocks = cells.div_ceil(SCAN_BLOCK);
        let mut len = blocks;
        loop {
            scan_levels.push(ScanLevel { sums: GpuVec::new(ctx, "scan sums", len)?, scanned: GpuVec::new(ctx, "scan sums scanned", len)? });
            if len <= 1 || blocks <= FEW_BLOCKS {
                break;
            }
            len = len.div_ceil(SCAN_BLOCK);
        }
        let starts = GpuVec::new(ctx, "cell starts", cells + 1)?;
        starts.write(ctx, cells, &[n]);
        Ok(Self { counts: GpuVec::new(ctx, "cell counts", cells)?, starts, slots: GpuVec::new(ctx, "cell slots", slots)?, scan_levels })
    }
}

/// Bit 30, set in the bits of an id or rank stored as a w component: for a value below 2^29 the
/// float is then normal (exponent 128 to 191), which no flushing of subnormals can change
/// (`TAG_BIT` in `shaders/common.wgsl`). Ids and ranks are below 2^29 (a storage buffer holds
/// at most 2^27 vec4s on the devices we know).
pub const TAG_BIT: u32 = 1 << 30;

/// An id or rank (below 2^29) as a w component.
fn tag(x: u32) -> f32 {
    debug_assert!(x < TAG_BIT / 2);
    f32::from_bits(x | TAG_BIT)
}

/// The id or rank of a w component.
fn untag(w: f32) -> u32 {
    w.to_bits() & !TAG_BIT
}

/// Positions as the GPU stores them: `ids[k]` in the w of `pos[k]`.
pub fn pack_pos(pos: &[Vec4], ids: &[u32]) -> Vec<Vec4> {
    pos.iter().zip(ids).map(|(p, &id)| p.truncate().extend(tag(id))).collect()
}

/// The stored state split again: positions and velocities with w = 0, and the id of each slot.
pub fn unpack_state(pos: &[Vec4], vel: &[Vec4]) -> (Particles, Vec<u32>) {
    (Particles::new(without_w(pos), without_w(vel)), ids_of(pos))
}

/// The vectors with w = 0 (the id or rank the GPU keeps there dropped).
pub fn without_w(v: &[Vec4]) -> Vec<Vec4> {
    v.iter().map(|q| q.truncate().extend(0.0)).collect()
}

/// The ids stored in these positions' w.
pub fn ids_of(pos: &[Vec4]) -> Vec<u32> {
    pos.iter().map(|p| untag(p.w)).collect()
}

/// The ranks the hash stage (or the fused collide) wrote into the velocities' w.
pub fn ranks_of(vel: &[Vec4]) -> Vec<u32> {
    vel.iter().map(|v| untag(v.w)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_survive_packing_as_normal_floats() {
        // Every id below 2^29 comes back, and is stored as a normal finite float (a subnormal
        // could be flushed to zero on the way).
        let ids = [0u32, 1, 7, 0x007f_ffff, 0x0080_0000, (1 << 27) + 5, (1 << 29) - 1];
        let pos: Vec<Vec4> = (0..ids.len()).map(|k| Vec4::new(k as f32, -1.5, 2.0, 0.0)).collect();
        let vel: Vec<Vec4> = pos.iter().map(|p| (p.truncate() * 2.0).extend(tag(3))).collect();
        let packed = pack_pos(&pos, &ids);
        assert!(packed.iter().all(|p| p.w.is_normal()), "{packed:?}");
        let (back, got) = unpack_state(&packed, &vel);
        assert_eq!(got, ids);
        assert_eq!(back.pos, pos);
        assert!(back.vel.iter().zip(&vel).all(|(a, b)| a.truncate() == b.truncate() && a.w == 0.0));
        assert_eq!(ranks_of(&vel), vec![3; ids.len()]);
    }
}
