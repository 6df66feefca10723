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

#[cfg(test)]
mod tests {
    #[test]
    fn scan() {
        let mut s = [9; 5];
        assert_eq!(super::exclusive_scan(&[1, 0, 3, 2, 0], &mut s), 6);
        assert_eq!(s, [0, 1, 1, 4, 6]);
    }
}
