//! Cubic-spline smoothing kernel, Eq. (5) of Yang, Liu & Peng (2014).
//!
//! W(s, h) = α_d [(2−s)³ − 4(1−s)³] for 0 ≤ s < 1, α_d (2−s)³ for 1 ≤ s < 2, 0 otherwise,
//! with s = r/h and α_d = 5/(14πh²) in 2D. This is exactly Monaghan's M4 spline
//! (10/(7πh²)·[1 − 1.5s² + 0.75s³] on its own form). The support is 2h.
//!
//! The kernel is evaluated branch-free with `q2 = max(2−s, 0)` and `q1 = max(1−s, 0)`:
//! W = α_d (q2³ − 4 q1³), dW/dr = (α_d/h)(−3 q2² + 12 q1²).

use std::f64::consts::PI;

/// The 2D cubic spline of Eq. (5) for one smoothing length `h` [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CubicSpline {
    /// Smoothing length h [m].
    pub h: f64,
    inv_h: f64,
    /// α_d = 5/(14πh²) [1/m²].
    alpha: f64,
    /// α_d / h [1/m³].
    alpha_over_h: f64,
}

impl CubicSpline {
    /// Kernel with smoothing length `h` [m] (h > 0).
    pub fn new(h: f64) -> Self {
        assert!(
            h > 0.0 && h.is_finite(),
            "smoothing length must be positive"
        );
        let alpha = 5.0 / (14.0 * PI * h * h);
        Self {
            h,
            inv_h: 1.0 / h,
            alpha,
            alpha_over_h: alpha / h,
        }
    }

    /// Support radius 2h [m].
    #[inline]
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// W(r) [1/m²].
    #[inline(always)]
    pub fn w(&self, r: f64) -> f64 {
        let s = r * self.inv_h;
        let q2 = (2.0 - s).max(0.0);
        let q1 = (1.0 - s).max(0.0);
        self.alpha * (q2 * q2 * q2 - 4.0 * q1 * q1 * q1)
    }

    /// dW/dr [1/m³] (≤ 0 inside the support).
    #[inline(always)]
    pub fn dw_dr(&self, r: f64) -> f64 {
        let s = r * self.inv_h;
        let q2 = (2.0 - s).max(0.0);
        let q1 = (1.0 - s).max(0.0);
        self.alpha_over_h * (12.0 * q1 * q1 - 3.0 * q2 * q2)
    }

    /// F(r) = (dW/dr)/r [1/m⁴], so that ∇_a W_ab = F(r_ab) r_ab (r_ab = r_a − r_b).
    /// Finite as r → 0 (the limit is −12 α_d/h²).
    #[inline(always)]
    pub fn grad_factor(&self, r: f64) -> f64 {
        if r > 0.0 {
            self.dw_dr(r) / r
        } else {
            -12.0 * self.alpha_over_h * self.inv_h
        }
    }

    /// W(r) and F(r) = (dW/dr)/r together, for a pair at distance r > 0 (the pair geometry is
    /// computed once per pair).
    #[inline(always)]
    pub fn w_and_grad_factor(&self, r: f64) -> (f64, f64) {
        let s = r * self.inv_h;
        let q2 = (2.0 - s).max(0.0);
        let q1 = (1.0 - s).max(0.0);
        let w = self.alpha * (q2 * q2 * q2 - 4.0 * q1 * q1 * q1);
        let dw = self.alpha_over_h * (12.0 * q1 * q1 - 3.0 * q2 * q2);
        (w, dw / r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Riemann sum of f(x, y) over a square lattice of spacing `d` covering the support.
    fn integrate(k: &CubicSpline, d: f64, mut f: impl FnMut(f64, f64, f64) -> f64) -> f64 {
        let n = (k.support() / d).ceil() as i64 + 1;
        let mut sum = 0.0;
        for i in -n..=n {
            for j in -n..=n {
                // Offset lattice so that the origin is not a node (F is finite there anyway).
                let x = (i as f64 + 0.5) * d;
                let y = (j as f64 + 0.5) * d;
                let r = (x * x + y * y).sqrt();
                sum += f(x, y, r) * d * d;
            }
        }
        sum
    }

    #[test]
    fn paper_form_equals_m4_form() {
        let k = CubicSpline::new(1.3e-3);
        for i in 0..200 {
            let s = i as f64 * 0.01;
            let m4 = if s < 1.0 {
                10.0 / (7.0 * PI * k.h * k.h) * (1.0 - 1.5 * s * s + 0.75 * s * s * s)
            } else if s < 2.0 {
                10.0 / (7.0 * PI * k.h * k.h) * 0.25 * (2.0 - s).powi(3)
            } else {
                0.0
            };
            let w = k.w(s * k.h);
            assert!(
                (w - m4).abs() <= 1e-12 * m4.abs().max(1.0),
                "s = {s}: {w} vs {m4}"
            );
        }
    }

    #[test]
    fn derivative_matches_finite_difference() {
        let k = CubicSpline::new(0.7);
        for i in 1..199 {
            let r = i as f64 * 0.01 * k.h;
            let e = 1e-7 * k.h;
            let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
            let scale = k.alpha_over_h;
            assert!((k.dw_dr(r) - fd).abs() < 1e-6 * scale, "r = {r}");
            let (w, f) = k.w_and_grad_factor(r);
            assert_eq!(w, k.w(r));
            assert!((f - k.dw_dr(r) / r).abs() <= 1e-12 * (k.dw_dr(r) / r).abs());
        }
        assert_eq!(k.w(2.0 * k.h), 0.0);
        assert_eq!(k.dw_dr(2.0 * k.h), 0.0);
        assert_eq!(k.w(5.0 * k.h), 0.0);
    }

    /// F(0) is the limit of F(r) = (dW/dr)/r as r → 0, −12 α_d/h² (finite: a pair at one
    /// point, whose r_ab is zero, then has a zero gradient rather than NaN).
    #[test]
    fn grad_factor_at_zero_is_its_limit() {
        for h in [1e-3, 0.7, 3.0] {
            let k = CubicSpline::new(h);
            let at0 = k.grad_factor(0.0);
            // F(s h) = (α_d/h²)(−12 + 9 s) near 0; at s = 1e-4 the cancellation in dW/dr
            // costs 1e-12, the slope 7.5e-5.
            let near = k.grad_factor(1e-4 * h);
            assert!(at0.is_finite(), "h = {h}: {at0}");
            assert!(
                (at0 - near).abs() <= 1e-4 * near.abs(),
                "h = {h}: {at0} vs {near}"
            );
            let limit = -12.0 * 5.0 / (14.0 * PI * h.powi(4));
            assert!(
                (at0 - limit).abs() <= 1e-12 * limit.abs(),
                "h = {h}: {at0} vs {limit}"
            );
        }
    }

    proptest::proptest! {
        /// ∫W = 1, ∫x W = 0, ∫∇W = 0, ∫x ∂W/∂x = −1 (and ∫y ∂W/∂x = 0) for random h.
        #[test]
        fn kernel_moments(h in 1e-5f64..10.0) {
            let k = CubicSpline::new(h);
            let d = h / 60.0;
            let m0 = integrate(&k, d, |_, _, r| k.w(r));
            let mx = integrate(&k, d, |x, _, r| x * k.w(r)) / h;
            let gx = integrate(&k, d, |x, _, r| k.grad_factor(r) * x) * h;
            let xgx = integrate(&k, d, |x, _, r| x * k.grad_factor(r) * x);
            let ygx = integrate(&k, d, |x, y, r| y * k.grad_factor(r) * x);
            proptest::prop_assert!((m0 - 1.0).abs() < 1e-3, "∫W = {}", m0);
            proptest::prop_assert!(mx.abs() < 1e-9, "∫xW/h = {}", mx);
            proptest::prop_assert!(gx.abs() < 1e-9, "h∫∂W/∂x = {}", gx);
            proptest::prop_assert!((xgx + 1.0).abs() < 2e-3, "∫x∂W/∂x = {}", xgx);
            proptest::prop_assert!(ygx.abs() < 1e-9, "∫y∂W/∂x = {}", ygx);
        }
    }
}
