//! Momentum equation, Eq. (12): the symmetric pressure term and Morris' laminar viscosity.
//!
//! du_a/dt = g − Σ_b m_b (P_a/ρ_a² + P_b/ρ_b²) ∇_a W_ab
//!             + Σ_b m_b (μ_a+μ_b) (r_ab·∇_a W_ab) / (ρ_a ρ_b (r_ab² + 0.01h²)) u_ab + Σ_b F^I_ab/m_a
//!
//! (The "·" before ∇W in the paper's Eq. (10) is a typo for a plain product.) With
//! ∇_a W_ab = f·r_ab, f = (dW/dr)/r, both sums are scalars times a vector, so each function here
//! returns the scalar; every pair term is antisymmetric in (a, b) after multiplying by m_a.

/// Pressure-term scalar: the acceleration of a due to b is `coef · r_ab` [m/s²], with
/// P_a/ρ_a² and P_b/ρ_b² precomputed per particle.
#[inline(always)]
pub fn pressure_coef(mb: f64, pa_over_rho2: f64, pb_over_rho2: f64, f: f64) -> f64 {
    -mb * (pa_over_rho2 + pb_over_rho2) * f
}

/// Viscous-term scalar: the acceleration of a due to b is `coef · u_ab` [m/s²], with
/// `mu_sum` = μ_a + μ_b, `inv_rho_ab` = 1/(ρ_a ρ_b) and `inv_reg` = 1/(r² + 0.01h²).
#[inline(always)]
pub fn viscous_coef(mb: f64, mu_sum: f64, inv_rho_ab: f64, r2: f64, inv_reg: f64, f: f64) -> f64 {
    mb * mu_sum * f * r2 * inv_rho_ab * inv_reg
}
