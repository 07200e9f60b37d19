//! Average ranks with tie groups (`scipy.stats.rankdata(x, 'average')`).

/// Ranks `1..=n` of `x` (ties get the average of the ranks they span) and the sizes of the
/// tie groups (only groups of two or more). `x` must be NaN-free (the callers check).
pub fn average_ranks(x: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let n = x.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| x[a].total_cmp(&x[b]).then(a.cmp(&b)));
    let mut ranks = vec![0.0; n];
    let mut ties = Vec::new();
    let mut i = 0;
    while i < n {
        let mut j = i + 1;
        while j < n && x[order[j]] == x[order[i]] {
            j += 1;
        }
        // Positions i..j (0-based) hold equal values: ranks i+1 ..= j, average (i + 1 + j) / 2.
        let r = 0.5 * ((i + 1 + j) as f64);
        for &k in &order[i..j] {
            ranks[k] = r;
        }
        if j - i > 1 {
            ties.push(j - i);
        }
        i = j;
    }
    (ranks, ties)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `scipy.stats.rankdata([3, 1, 4, 1, 5, 9, 2, 6, 5], 'average')`
    /// = [4, 1.5, 5, 1.5, 6.5, 9, 3, 8, 6.5].
    #[test]
    fn average_ranks_match_rankdata() {
        let (r, t) = average_ranks(&[3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0, 5.0]);
        assert_eq!(r, vec![4.0, 1.5, 5.0, 1.5, 6.5, 9.0, 3.0, 8.0, 6.5]);
        assert_eq!(t, vec![2, 2]);
        assert_eq!(average_ranks(&[]), (vec![], vec![]));
    }
}
