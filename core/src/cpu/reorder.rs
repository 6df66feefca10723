/*!
CPU twin of `shaders/reorder.wgsl`: the counting sort's scatter. Each particle goes to
`cell_start[hash] + rank`, carrying its position, velocity and id, so the state ends in cell order;
the counters of the used cells are zeroed for the next step.
*/

use glam::Vec4;

/// Source arrays of the scatter.
pub struct Unsorted<'a> {
    /// Cell hash per particle.
    pub hashes: &'a [u32],
    /// Rank within the cell per particle.
    pub ranks: &'a [u32],
    /// Start of each cell.
    pub starts: &'a [u32],
    /// Positions.
    pub pos: &'a [Vec4],
    /// Velocities.
    pub vel: &'a [Vec4],
    /// Particle ids.
    pub ids: &'a [u32],
}

/// Scatters one more array of the particles (the granular laws' spins and contact slots) as
/// [`reorder`] scatters the state (before it: it zeroes the counters).
pub fn scatter<T: Copy + Send + Sync>(src: &Unsorted, data: &[T], out: &mut [T]) {
    for (i, x) in data.iter().enumerate() {
        out[(src.starts[src.hashes[i] as usize] + src.ranks[i]) as usize] = *x;
    }
}

/// Scatter into sorted order, zeroing each used cell's counter (as the shader does).
pub fn reorder(src: &Unsorted, counts: &mut [u32], pos: &mut [Vec4], vel: &mut [Vec4], ids: &mut [u32]) {
    for i in 0..src.pos.len() {
        let h = src.hashes[i] as usize;
        let dst = (src.starts[h] + src.ranks[i]) as usize;
        pos[dst] = src.pos[i];
        vel[dst] = src.vel[i];
        ids[dst] = src.ids[i];
        counts[h] = 0;
    }
}
