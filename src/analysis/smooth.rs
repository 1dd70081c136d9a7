//! Time smoothing of the drag, Eqs. (26)–(27):
//!
//! D_s = Σ_t D_t W^t((s − t)/h^t) / Σ_t W^t((s − t)/h^t),
//! W^t(s') = (2 − s')³ − 4(1 − s')³ for 0 ≤ s' < 1, (2 − s')³ for 1 ≤ s' < 2, 0 beyond,
//!
//! with s' = |s − t|/h^t (the kernel is even in time). The paper uses h^t = 0.01 s. The
//! normalisation by Σ W makes the smoothing of a constant that constant everywhere; near the
//! ends of a series the window is one-sided, so a trend is only reproduced farther than 2h^t
//! from them (no extrapolation is attempted: the weighted mean is what Eq. 26 defines).

/// W^t of Eq. (27) at s' ≥ 0 (unnormalised: the normalisation cancels in Eq. 26).
#[inline]
pub fn kernel(s: f64) -> f64 {
    let q2 = (2.0 - s).max(0.0);
    let q1 = (1.0 - s).max(0.0);
    q2 * q2 * q2 - 4.0 * q1 * q1 * q1
}

/// Eq. (26) at every sample time of `t` (ascending) for values `v`, smoothing length `ht` [s]
/// (> 0). Non-finite values are skipped. O(n · samples per window).
pub fn smooth(t: &[f64], v: &[f64], ht: f64) -> Vec<f64> {
    smooth_at(t, t, v, ht)
}

/// Eq. (26) at the times `at` (ascending) of the values `v` taken at the times `t`
/// (ascending), smoothing length `ht` [s] (> 0): the smoothing of interval means placed at
/// their intervals' middles, read at the rows' times. Non-finite values are skipped.
pub fn smooth_at(at: &[f64], t: &[f64], v: &[f64], ht: f64) -> Vec<f64> {
    assert_eq!(t.len(), v.len());
    assert!(ht > 0.0, "smoothing length must be positive");
    let n = t.len();
    let reach = 2.0 * ht;
    let mut out = Vec::with_capacity(at.len());
    let mut lo = 0;
    for &s in at {
        while lo < n && t[lo] < s - reach {
            lo += 1;
        }
        let (mut num, mut den) = (0.0, 0.0);
        let mut j = lo;
        while j < n && t[j] <= s + reach {
            if v[j].is_finite() {
                let w = kernel((s - t[j]).abs() / ht);
                num += w * v[j];
                den += w;
            }
            j += 1;
        }
        out.push(if den > 0.0 { num / den } else { f64::NAN });
    }
    out
}

/// The middles of the intervals that the rows of a series' time column `t` end (the first
/// row's own time: its forces are instantaneous), where `series.csv`'s interval means belong.
pub fn interval_middles(t: &[f64]) -> Vec<f64> {
    (0..t.len())
        .map(|i| {
            if i == 0 {
                t[0]
            } else {
                0.5 * (t[i - 1] + t[i])
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kernel_is_eq_27() {
        assert_eq!(kernel(0.0), 8.0 - 4.0);
        assert!((kernel(0.5) - (1.5f64.powi(3) - 4.0 * 0.5f64.powi(3))).abs() < 1e-15);
        assert!((kernel(1.5) - 0.125).abs() < 1e-15);
        assert_eq!(kernel(2.0), 0.0);
        assert_eq!(kernel(3.0), 0.0);
    }

    #[test]
    fn constant_stays_constant_and_ramp_stays_ramp_away_from_ends() {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-3).collect();
        let c = smooth(&t, &vec![3.25; t.len()], 0.01);
        assert!(c.iter().all(|&x| (x - 3.25).abs() < 1e-12));
        let ramp: Vec<f64> = t.iter().map(|&x| 2.0 + 5.0 * x).collect();
        let s = smooth(&t, &ramp, 0.01);
        for i in 0..t.len() {
            let interior = t[i] >= 0.02 && t[i] <= t[t.len() - 1] - 0.02;
            if interior {
                assert!((s[i] - ramp[i]).abs() < 1e-10, "t = {}: {}", t[i], s[i]);
            }
        }
        // At the ends the window is one-sided: the mean lags the ramp (documented).
        assert!(s[0] > ramp[0]);
    }

    #[test]
    fn interval_means_at_their_middles_have_no_lag() {
        // The means over 10 ms intervals of a ramp, written at the intervals' ends: read at the
        // rows' times they are the ramp there (away from the ends), where placed at the rows'
        // times they lag it by half an interval.
        let t: Vec<f64> = (0..300).map(|i| i as f64 * 1e-2).collect();
        let ramp = |x: f64| 2.0 + 5.0 * x;
        let means: Vec<f64> = (0..t.len())
            .map(|i| {
                if i == 0 {
                    ramp(0.0)
                } else {
                    ramp(t[i] - 0.005)
                }
            })
            .collect();
        let mid = interval_middles(&t);
        assert_eq!((mid[0], mid[1]), (0.0, 0.005));
        let at_middles = smooth_at(&t, &mid, &means, 0.01);
        let at_ends = smooth(&t, &means, 0.01);
        for i in 5..t.len() - 5 {
            assert!((at_middles[i] - ramp(t[i])).abs() < 1e-10, "t = {}", t[i]);
            assert!(
                (at_ends[i] - (ramp(t[i]) - 0.025)).abs() < 1e-10,
                "t = {}",
                t[i]
            );
        }
    }

    #[test]
    fn noise_is_reduced() {
        let t: Vec<f64> = (0..4000).map(|i| i as f64 * 1e-3).collect();
        let mut seed = 7u64;
        let v: Vec<f64> = t
            .iter()
            .map(|_| {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                10.0 + ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
            })
            .collect();
        let s = smooth(&t, &v, 0.01);
        let var = |x: &[f64]| {
            let m = x.iter().sum::<f64>() / x.len() as f64;
            x.iter().map(|a| (a - m).powi(2)).sum::<f64>() / x.len() as f64
        };
        assert!(var(&s[100..3900]) < 0.1 * var(&v[100..3900]));
    }
}
