//! Continuity equation, Eq. (9): dρ_a/dt = Σ_b m_b u_ab · ∇_a W_ab.

/// The contribution of neighbor b to dρ_a/dt [kg/(m³ s)], with `(dx, dy)` = r_a − r_b,
/// `(dux, duy)` = u_a − u_b and `f` = (dW/dr)/r, so that ∇_a W_ab = f·r_ab.
#[inline(always)]
pub fn density_rate(mb: f64, dux: f64, duy: f64, dx: f64, dy: f64, f: f64) -> f64 {
    mb * (dux * dx + duy * dy) * f
}
