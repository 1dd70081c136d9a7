//! Linear equation of state, Eq. (11): P = c²(ρ − ρ0) (Morris et al. 1997). Negative pressures
//! are allowed.

/// Pressure [Pa] from density `rho` [kg/m³].
#[inline(always)]
pub fn pressure(rho: f64, rho0: f64, c2: f64) -> f64 {
    c2 * (rho - rho0)
}

/// Density [kg/m³] from pressure `p` [Pa] (the inverse of Eq. 11).
#[inline(always)]
pub fn density(p: f64, rho0: f64, c2: f64) -> f64 {
    rho0 + p / c2
}

#[cfg(test)]
mod tests {
    #[test]
    fn inverse() {
        let p = super::pressure(1001.5, 1000.0, 1e4);
        assert!((p - 1.5e4).abs() < 1e-9);
        assert!((super::density(p, 1000.0, 1e4) - 1001.5).abs() < 1e-12);
    }
}
