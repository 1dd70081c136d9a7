//! Porous damping layer at the inlet, Eqs. (23)–(25) (Sollitt & Cross 1972; Huang et al. 2003):
//!
//! du/dt = … − (ν n_w/K_p + C_f n_w² |u| / √K_p) · u_y ŷ      (Eq. 23, y component only)
//! K_p = 1.643e-7 · n_w³/(1 − n_w)² · (d/d0)^1.57,  d0 = 0.01 m    (Eq. 24)
//! C_f = 100 · (d √(n_w/K_p))^(−1.5)                               (Eq. 25)
//!
//! The rate λ(|u|) = ν n_w/K_p + C_f n_w² |u|/√K_p is huge (≈ 11 s⁻¹ + 6.6e4 s⁻¹·|u| for the
//! paper's d = 1 mm, n_w = 0.9), so the damping is applied implicitly once per step,
//! u_y ← u_y / (1 + λ Δt) with λ from the speed after the step: stable and monotone at every
//! time step the fluid allows (docs/method.md §4). Only fluid particles with x inside the layer
//! are damped, and only their u_y: the x-momentum balance is untouched.

/// K_p of Eq. (24) [m²] for porosity `n_w` [-] and grain diameter `d` [m].
pub fn permeability(n_w: f64, d: f64) -> f64 {
    1.643e-7 * n_w.powi(3) / (1.0 - n_w).powi(2) * (d / 0.01).powf(1.57)
}

/// C_f of Eq. (25) [-].
pub fn inertial_coefficient(n_w: f64, d: f64, k_p: f64) -> f64 {
    100.0 * (d * (n_w / k_p).sqrt()).powf(-1.5)
}

/// A layer x ∈ [x_start, x_start + thickness) (periodic in x).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PorousLayer {
    pub x_start: f64,
    pub thickness: f64,
    /// ν n_w / K_p [1/s].
    pub linear: f64,
    /// C_f n_w² / √K_p [1/m].
    pub quadratic: f64,
    length: f64,
}

impl PorousLayer {
    /// The layer for kinematic viscosity `nu` [m²/s], porosity `n_w`, grain diameter `d` [m],
    /// in a channel of period `length` [m].
    pub fn new(x_start: f64, thickness: f64, n_w: f64, d: f64, nu: f64, length: f64) -> Self {
        let k_p = permeability(n_w, d);
        let c_f = inertial_coefficient(n_w, d, k_p);
        Self {
            x_start,
            thickness,
            linear: nu * n_w / k_p,
            quadratic: c_f * n_w * n_w / k_p.sqrt(),
            length,
        }
    }

    /// Whether x [m] (in [0, L)) lies inside the layer.
    #[inline]
    pub fn contains(&self, x: f64) -> bool {
        let d = x - self.x_start;
        // For x and x_start in [0, L) this is d.rem_euclid(L), without the division.
        let d = if d.abs() < self.length {
            if d < 0.0 {
                d + self.length
            } else {
                d
            }
        } else {
            d.rem_euclid(self.length)
        };
        d < self.thickness
    }

    /// The damping rate λ [1/s] at speed `speed` [m/s].
    #[inline]
    pub fn rate(&self, speed: f64) -> f64 {
        self.linear + self.quadratic * speed
    }

    /// u_y after one implicit damping step of size `dt` at speed `speed`.
    #[inline]
    pub fn damp(&self, vy: f64, speed: f64, dt: f64) -> f64 {
        vy / (1.0 + self.rate(speed) * dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_coefficients() {
        // The paper: K_p = 3.2e-7 and C_f = 46.3 for d = 1 mm, n_w = 0.9.
        let k = permeability(0.9, 1e-3);
        let c = inertial_coefficient(0.9, 1e-3, k);
        assert!((k - 3.22e-7).abs() < 0.01e-7, "K_p = {k}");
        assert!((c - 46.3).abs() < 0.1, "C_f = {c}");
        // docs/method.md §1: λ = 11.2 s⁻¹ + 6.61e4 s⁻¹ per m/s for ν = 4e-6.
        let l = PorousLayer::new(0.0, 0.05, 0.9, 1e-3, 4e-6, 0.4);
        assert!((l.linear - 11.2).abs() < 0.1 && (l.quadratic - 6.61e4).abs() < 0.01e4);
    }

    #[test]
    fn implicit_damping_is_monotone_and_stable() {
        let l = PorousLayer::new(0.0, 0.05, 0.9, 1e-3, 4e-6, 0.4);
        // At 7 m/s and dt = 1e-5 s the explicit step would overshoot (λΔt ≈ 4.6).
        let v = l.damp(1.0, 7.0, 1e-5);
        assert!(v > 0.0 && v < 0.2, "{v}");
        assert!(l.contains(0.0) && l.contains(0.049) && !l.contains(0.05) && !l.contains(0.39));
        let wrapped = PorousLayer::new(0.38, 0.05, 0.9, 1e-3, 4e-6, 0.4);
        assert!(wrapped.contains(0.39) && wrapped.contains(0.01) && !wrapped.contains(0.04));
    }
}
