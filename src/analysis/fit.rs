//! Power-law fits D = α U^β by least squares in log–log (the paper's Figs. 10–11), over a
//! velocity range or piecewise about a breakpoint.

use serde::Serialize;

/// A fitted power law and its quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PowerFit {
    /// α [N/m / (m/s)^β].
    pub alpha: f64,
    /// β [-].
    pub beta: f64,
    /// Coefficient of determination of the log–log fit [-].
    pub r2: f64,
    /// Standard error of β [-].
    pub beta_se: f64,
    /// Points used.
    pub n: usize,
    /// Velocity range of the points used [m/s].
    pub u_min: f64,
    pub u_max: f64,
}

impl PowerFit {
    /// `n + 1` points of α U^β, evenly spaced in ln U over the fitted range (to draw the fit).
    pub fn curve(&self, n: usize) -> Vec<(f64, f64)> {
        (0..=n)
            .map(|k| {
                let x = self.u_min * (self.u_max / self.u_min).powf(k as f64 / n as f64);
                (x, self.alpha * x.powf(self.beta))
            })
            .collect()
    }
}

/// Least squares of ln D = ln α + β ln U over the points with U in [u_lo, u_hi] and U, D > 0
/// (finite). None with fewer than three points or no spread in U.
pub fn power_law(u: &[f64], d: &[f64], u_lo: f64, u_hi: f64) -> Option<PowerFit> {
    let pts: Vec<(f64, f64)> = u
        .iter()
        .zip(d)
        .filter(|(&u, &d)| u.is_finite() && d.is_finite() && u > 0.0 && d > 0.0)
        .filter(|(&u, _)| u >= u_lo && u <= u_hi)
        .map(|(&u, &d)| (u.ln(), d.ln()))
        .collect();
    let n = pts.len();
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let beta = sxy / sxx;
    let ln_alpha = my - beta * mx;
    let sse: f64 = pts
        .iter()
        .map(|p| (p.1 - ln_alpha - beta * p.0).powi(2))
        .sum();
    let r2 = if syy > 0.0 { 1.0 - sse / syy } else { 1.0 };
    let beta_se = if n > 2 {
        (sse / (nf - 2.0) / sxx).sqrt()
    } else {
        f64::NAN
    };
    let (u_min, u_max) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), p| {
        (a.min(p.0.exp()), b.max(p.0.exp()))
    });
    Some(PowerFit {
        alpha: ln_alpha.exp(),
        beta,
        r2,
        beta_se,
        n,
        u_min,
        u_max,
    })
}

/// The velocity of the largest jump of `c` (e.g. the smoothed drag coefficient) along the
/// run: the largest |difference of the means of ln c over the `window` samples after and
/// before| a sample, among samples with u in [u_lo, u_hi]. None if too few samples.
pub fn largest_jump(u: &[f64], c: &[f64], u_lo: f64, u_hi: f64, window: usize) -> Option<f64> {
    let idx: Vec<usize> = (0..u.len())
        .filter(|&i| u[i] >= u_lo && u[i] <= u_hi && c[i].is_finite() && c[i] > 0.0)
        .collect();
    let w = window.max(1);
    if idx.len() < 2 * w + 1 {
        return None;
    }
    let lc: Vec<f64> = idx.iter().map(|&i| c[i].ln()).collect();
    let mut prefix = vec![0.0; lc.len() + 1];
    for (k, v) in lc.iter().enumerate() {
        prefix[k + 1] = prefix[k] + v;
    }
    let mean = |a: usize, b: usize| (prefix[b] - prefix[a]) / (b - a) as f64;
    let (mut best, mut at) = (-1.0, None);
    for k in w..lc.len() - w {
        let jump = (mean(k, k + w) - mean(k - w, k)).abs();
        if jump > best {
            best = jump;
            at = Some(0.5 * (u[idx[k - 1]] + u[idx[k]]));
        }
    }
    at
}

/// `c` where u is at its largest so far, NaN elsewhere (which [`largest_jump`] leaves out):
/// a jump of the drag coefficient *with velocity* is read along the accelerating flow, not
/// where u has levelled off and the coefficient swings with the shedding at one velocity.
pub fn on_rising_velocity(u: &[f64], c: &[f64]) -> Vec<f64> {
    let mut top = f64::NEG_INFINITY;
    u.iter()
        .zip(c)
        .map(|(&ui, &ci)| {
            if ui >= top {
                top = ui;
                ci
            } else {
                f64::NAN
            }
        })
        .collect()
}

/// Fits below and above the breakpoint `u_break` within [u_lo, u_hi].
pub fn piecewise(
    u: &[f64],
    d: &[f64],
    u_lo: f64,
    u_hi: f64,
    u_break: f64,
) -> (Option<PowerFit>, Option<PowerFit>) {
    (
        power_law(u, d, u_lo, u_break.min(u_hi)),
        power_law(u, d, u_break.max(u_lo), u_hi),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// u rises to 2 m/s with a 30 % step of c at u = 1.2, then levels off near 2 m/s where c
    /// swings by a factor 2: the jump along the rising velocity is the one at 1.2; over all
    /// samples it is the plateau's.
    #[test]
    fn the_jump_is_read_on_the_rising_velocity() {
        let mut u = Vec::new();
        let mut c = Vec::new();
        for i in 0..400 {
            let ui = 0.3 + 1.7 * i as f64 / 399.0;
            u.push(ui);
            c.push(if ui < 1.2 { 1.0 } else { 1.3 });
        }
        for i in 0..400 {
            u.push(2.0 - 0.01 * (i as f64 * 0.1).sin().abs());
            c.push(if (i / 50) % 2 == 0 { 1.3 } else { 2.6 });
        }
        let all = largest_jump(&u, &c, 0.2, f64::INFINITY, 20).unwrap();
        assert!(all > 1.95, "over all samples: {all}");
        let rising = largest_jump(&u, &on_rising_velocity(&u, &c), 0.2, f64::INFINITY, 20).unwrap();
        assert!(
            (rising - 1.2).abs() < 0.01,
            "on the rising velocity: {rising}"
        );
    }

    fn noise(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    #[test]
    fn recovers_exponent_with_noise() {
        let mut seed = 3u64;
        let u: Vec<f64> = (0..3000).map(|i| 0.2 + i as f64 * 1e-3).collect();
        let d: Vec<f64> = u
            .iter()
            .map(|&u| 7.5 * u.powf(4.0 / 3.0) * (1.0 + 0.05 * noise(&mut seed)))
            .collect();
        let f = power_law(&u, &d, 0.2, 10.0).unwrap();
        assert!((f.beta - 4.0 / 3.0).abs() < 0.01, "{f:?}");
        assert!((f.alpha - 7.5).abs() / 7.5 < 0.01);
        assert!(f.r2 > 0.99 && f.beta_se < 0.01 && f.n == 3000);
        // The range is honoured.
        let g = power_law(&u, &d, 1.0, 2.0).unwrap();
        assert!(g.u_min >= 1.0 && g.u_max <= 2.0 && g.n < 1100);
    }

    #[test]
    fn piecewise_with_a_jump_finds_breakpoint_and_both_exponents() {
        let mut seed = 11u64;
        let ub = 1.7;
        let u: Vec<f64> = (0..4000).map(|i| 0.2 + i as f64 * 7.5e-4).collect();
        let d: Vec<f64> = u
            .iter()
            .map(|&u| {
                let clean = if u < ub {
                    20.0 * u.powf(1.96)
                } else {
                    26.0 * u.powf(1.98)
                };
                clean * (1.0 + 0.03 * noise(&mut seed))
            })
            .collect();
        // The drag coefficient's jump (C_D ∝ D/U²).
        let cd: Vec<f64> = u.iter().zip(&d).map(|(u, d)| d / (u * u)).collect();
        let b = largest_jump(&u, &cd, 0.2, 10.0, 50).unwrap();
        assert!((b - ub).abs() / ub < 0.02, "breakpoint {b}");
        let (lo, hi) = piecewise(&u, &d, 0.2, 10.0, b);
        let (lo, hi) = (lo.unwrap(), hi.unwrap());
        assert!((lo.beta - 1.96).abs() < 0.01, "{lo:?}");
        assert!((hi.beta - 1.98).abs() < 0.01, "{hi:?}");
    }

    #[test]
    fn too_few_points_is_none() {
        assert!(power_law(&[1.0, 2.0], &[1.0, 4.0], 0.0, 10.0).is_none());
        assert!(power_law(&[1.0, 1.0, 1.0], &[1.0, 4.0, 2.0], 0.0, 10.0).is_none());
    }
}
