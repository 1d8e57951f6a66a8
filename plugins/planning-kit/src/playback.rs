//! Playing a timed joint path back: the positions at any time, linear
//! between samples and held before the first and after the last.

/// The joint positions at time `t` of `samples` (in time order, at least
/// one), each read as (time, positions) through `sample`.
pub fn position_at<T>(samples: &[T], t: f64, sample: impl Fn(&T) -> (f64, &[f64])) -> Vec<f64> {
    let i = samples.partition_point(|s| sample(s).0 <= t);
    if i == 0 {
        return sample(&samples[0]).1.to_vec();
    }
    if i == samples.len() {
        return sample(&samples[i - 1]).1.to_vec();
    }
    let ((t0, a), (t1, b)) = (sample(&samples[i - 1]), sample(&samples[i]));
    let u = (t - t0) / (t1 - t0);
    a.iter().zip(b).map(|(x, y)| x + (y - x) * u).collect()
}

#[cfg(test)]
mod tests {
    use super::position_at;

    #[test]
    fn positions_are_linear_between_samples_and_held_at_the_ends() {
        let path = vec![(1.0, vec![0.0, 2.0]), (3.0, vec![1.0, 0.0])];
        let at = |t| position_at(&path, t, |(t, q)| (*t, q.as_slice()));
        assert_eq!(at(2.0), vec![0.5, 1.0]);
        assert_eq!(at(0.0), vec![0.0, 2.0]);
        assert_eq!(at(9.0), vec![1.0, 0.0]);
    }
}
