//! Interparticle force, Eq. (13), after Tartakovsky & Meakin (2005):
//!
//! F^I_ab = s_ab (m_a+m_b)/2 · cos(1.5π r_ab/(kh)) · r_ab/|r_ab|  for r_ab ≤ kh, else 0,
//!
//! repulsive for r < kh/3, attractive for kh/3 < r < kh. It enters Eq. (12) as F^I_ab/m_a.
//! s_ab = 5 m/s² and k = 2 in the paper. Which partners it acts between is a case choice
//! (`cohesion.with_walls`): by default fluid–fluid and fluid–wall pairs, so that wall particles
//! continue the fluid lattice and a fluid particle next to a wall feels the same balanced
//! neighbourhood as one in the bulk (the force is then zero at rest on the lattice).
//!
//! cos is the expensive part of the pair loop, so cos(1.5π s)/s is tabulated on s = r/(kh) with
//! piecewise cubic Hermite interpolation on 512 intervals (s = 1 is a node, so the cutoff is
//! exact): the relative interpolation error is below 2e-11 (tested).

use std::f64::consts::PI;

const INTERVALS: usize = 512;

/// Tabulated Eq. (13) for one strength s_ab [m/s²] and range kh [m].
#[derive(Debug, Clone)]
pub struct Cohesion {
    /// s_ab [m/s²].
    pub strength: f64,
    /// kh [m].
    pub range: f64,
    inv_range: f64,
    /// Cubic coefficients of cos(1.5π s) per interval in s, in powers of the local t ∈ [0, 1).
    coef: Vec<[f64; 4]>,
}

impl Cohesion {
    /// Eq. (13) with strength `s` [m/s²] and range `kh` [m]; the table covers r up to `support`.
    pub fn new(strength: f64, range: f64, support: f64) -> Self {
        let n_in = INTERVALS;
        let n_total = ((support / range) * n_in as f64).ceil() as usize + 1;
        let ds = 1.0 / n_in as f64;
        let f = |s: f64| (1.5 * PI * s).cos();
        let fp = |s: f64| -1.5 * PI * (1.5 * PI * s).sin();
        let coef = (0..n_total)
            .map(|i| {
                if i >= n_in {
                    return [0.0; 4];
                }
                let (s0, s1) = (i as f64 * ds, (i + 1) as f64 * ds);
                let (p0, p1) = (f(s0), f(s1));
                let (m0, m1) = (fp(s0) * ds, fp(s1) * ds);
                // Hermite basis in monomial form.
                [
                    p0,
                    m0,
                    -3.0 * p0 - 2.0 * m0 + 3.0 * p1 - m1,
                    2.0 * p0 + m0 - 2.0 * p1 + m1,
                ]
            })
            .collect();
        Self {
            strength,
            range,
            inv_range: 1.0 / range,
            coef,
        }
    }

    /// cos(1.5π r/(kh)) for r ≤ kh, 0 beyond (from the table).
    #[inline(always)]
    pub fn shape(&self, r: f64) -> f64 {
        let u = r * self.inv_range * INTERVALS as f64;
        let i = (u as usize).min(self.coef.len() - 1);
        let t = u - i as f64;
        let c = &self.coef[i];
        c[0] + t * (c[1] + t * (c[2] + t * c[3]))
    }

    /// Acceleration scalar on a due to b: the acceleration is `coef · r_ab` [m/s²], i.e.
    /// F^I_ab / m_a with F^I_ab = s (m_a+m_b)/2 · cos(…) · r_ab/r; takes m_a + m_b, 1/m_a,
    /// r and 1/r.
    #[inline(always)]
    pub fn accel_coef(&self, mass_sum: f64, inv_ma: f64, r: f64, inv_r: f64) -> f64 {
        self.strength * 0.5 * mass_sum * inv_ma * self.shape(r) * inv_r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_matches_cos() {
        let kh = 2e-3;
        let c = Cohesion::new(5.0, kh, 2e-3);
        let mut worst: f64 = 0.0;
        for i in 0..=100_000 {
            let r = i as f64 / 100_000.0 * kh;
            let exact = (1.5 * PI * r / kh).cos();
            worst = worst.max((c.shape(r) - exact).abs());
        }
        assert!(worst < 2e-11, "max error {worst}");
        // Repulsive below kh/3, attractive between kh/3 and kh.
        assert!(c.shape(0.3 * kh) > 0.0 && c.shape(0.34 * kh) < 0.0);
    }

    #[test]
    fn zero_beyond_range() {
        let c = Cohesion::new(5.0, 1e-3, 2e-3);
        assert!(c.shape(1e-3).abs() < 1e-12);
        assert_eq!(c.shape(1.2e-3), 0.0);
        assert_eq!(c.shape(1.999e-3), 0.0);
    }
}
