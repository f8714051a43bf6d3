//! Branch-free gathering of the indices where a test holds: what the E-step and the AcaG
//! density use to find the few points that need a second look, in their hot loops.

/// Replaces `out` with the indices in `0..n` where `keep` holds, in increasing order. Each
/// index is written, and the count advanced by the test's outcome: no branch to mispredict
/// where the kept indices are scattered (collecting a filter instead grew the vector through
/// a branch per index, which showed in profiles of the E-step). The indices gather in a
/// small block on the stack, so that `out` is neither zeroed nor grown per index.
#[inline(always)]
pub(crate) fn indices_where(n: usize, out: &mut Vec<usize>, keep: impl Fn(usize) -> bool) {
    const BLOCK: usize = 64;
    out.clear();
    let mut start = 0;
    while start < n {
        let end = (start + BLOCK).min(n);
        let mut block = [0usize; BLOCK];
        let mut count = 0;
        for i in start..end {
            block[count % BLOCK] = i;
            count += usize::from(keep(i));
        }
        out.extend_from_slice(&block[..count.min(BLOCK)]);
        start = end;
    }
}

#[cfg(test)]
mod tests {
    use super::indices_where;

    #[test]
    fn indices_where_is_the_filter_of_the_range() {
        for n in [0, 1, 63, 64, 65, 200] {
            for stride in [1, 2, 3, 7, 64, 1000] {
                let keep = |i: usize| (i * 31 + 5).is_multiple_of(stride);
                let mut out = vec![99; 5];
                indices_where(n, &mut out, keep);
                let filtered: Vec<usize> = (0..n).filter(|&i| keep(i)).collect();
                assert_eq!(out, filtered, "n {n}, stride {stride}");
            }
        }
    }
}
