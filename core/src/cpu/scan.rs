/*!
CPU twin of `shaders/scan.wgsl`: exclusive prefix sum of the cell counts, which gives each cell's
start in sorted order (its end is start + count).
*/

/// `starts[i] = sum(counts[..i])` for `i < counts.len()`; returns the total (`starts` may be
/// longer: the engine keeps the sentinel `starts[cells] = n` after the last cell).
pub fn exclusive_scan(counts: &[u32], starts: &mut [u32]) -> u32 {
    let mut sum = 0u32;
    for (s, &c) in starts.iter_mut().zip(counts) {
        *s = sum;
        sum += c;
    }
    sum
}

/// Cells per particle above which [`sparse_scan`] beats the dense loop: the loop's chain of adds
/// runs over every cell, the fill between occupied cells is a memset.
pub const SPARSE_CELLS_PER_PARTICLE: usize = 16;

/// [`exclusive_scan`] from the occupied cells instead of every count: `firsts` holds each
/// occupied cell once, in any order (the cells of the particles of rank 0). Sorts them, then
/// fills the starts between one occupied cell and the next.
pub fn sparse_scan(counts: &[u32], firsts: &mut [u32], starts: &mut [u32]) -> u32 {
    firsts.sort_unstable();
    let (mut sum, mut from) = (0u32, 0usize);
    for &h in firsts.iter() {
        let h = h as usize;
        starts[from..=h].fill(sum);
        sum += counts[h];
        from = h + 1;
    }
    starts[from..counts.len()].fill(sum);
    sum
}

#[cfg(test)]
mod tests {
    #[test]
    fn scan() {
        let mut s = [9; 5];
        assert_eq!(super::exclusive_scan(&[1, 0, 3, 2, 0], &mut s), 6);
        assert_eq!(s, [0, 1, 1, 4, 6]);
    }

    #[test]
    fn the_sparse_scan_is_the_scan() {
        let counts = [0, 2, 0, 0, 1, 0, 3, 0];
        let (mut dense, mut sparse) = ([7; 9], [7; 9]);
        assert_eq!(super::exclusive_scan(&counts, &mut dense), 6);
        assert_eq!(super::sparse_scan(&counts, &mut [6, 1, 4], &mut sparse), 6);
        assert_eq!(dense, sparse, "the sentinel past the cells left alone as well");
        let mut empty = [7; 4];
        assert_eq!(super::sparse_scan(&[0; 3], &mut [], &mut empty), 0);
        assert_eq!(empty, [0, 0, 0, 7]);
    }
}
