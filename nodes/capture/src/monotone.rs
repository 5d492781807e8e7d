//! The least-squares non-decreasing fit to a curve: pool adjacent violators (Ayer et al. 1955;
//! Barlow et al. 1972, "Statistical Inference under Order Restrictions"), for `monotone: true`.

/// Replace `g` by its least-squares non-decreasing fit (equal weights): each run of values
/// that falls is pooled into its mean, repeatedly, left to right.
pub fn make_monotone(g: &mut [f64]) {
    let mut blocks: Vec<(f64, usize)> = Vec::with_capacity(g.len());
    for &v in g.iter() {
        blocks.push((v, 1));
        while blocks.len() > 1 && blocks[blocks.len() - 2].0 > blocks[blocks.len() - 1].0 {
            let (b, nb) = blocks.pop().unwrap_or((0.0, 0));
            let (a, na) = blocks.pop().unwrap_or((0.0, 0));
            blocks.push(((a * na as f64 + b * nb as f64) / (na + nb) as f64, na + nb));
        }
    }
    let mut i = 0;
    for (v, n) in blocks {
        g[i..i + n].iter_mut().for_each(|x| *x = v);
        i += n;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn violators_are_pooled_into_their_mean() {
        // Worked by hand: 3 > 1 pools to (3 + 1) / 2 = 2 (not below the 1 before it); 5 > 0
        // pools to 2.5 (not below the 2s); 7 stays.
        let mut g = vec![1.0, 3.0, 1.0, 5.0, 0.0, 7.0];
        make_monotone(&mut g);
        assert_eq!(g, vec![1.0, 2.0, 2.0, 2.5, 2.5, 7.0]);
        // Already non-decreasing: unchanged, bit for bit.
        let mut up = vec![-1.0, 0.0, 0.0, 0.5];
        make_monotone(&mut up);
        assert_eq!(up, vec![-1.0, 0.0, 0.0, 0.5]);
        make_monotone(&mut []);
    }
}
