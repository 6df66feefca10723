/*!
CPU twin of `shaders/reorder.wgsl`: the counting sort's scatter. Each particle goes to
`cell_start[hash] + rank`, carrying its position, velocity and id, so the state ends in cell order.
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

/// Scatter into sorted order.
pub fn reorder(src: &Unsorted, pos: &mut [Vec4], vel: &mut [Vec4], ids: &mut [u32]) {
    for i in 0..src.pos.len() {
        let dst = (src.starts[src.hashes[i] as usize] + src.ranks[i]) as usize;
        pos[dst] = src.pos[i];
        vel[dst] = src.vel[i];
        ids[dst] = src.ids[i];
    }
}
