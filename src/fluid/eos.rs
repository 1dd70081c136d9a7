//! Linear equation of state, Eq. (11): P = c²(ρ − ρ0) (Morris et al. 1997), plus an optional
//! uniform offset P0 (case key `fluid.pressure_offset`; 0 in the paper's scheme). Negative
//! pressures are allowed.
//!
//! In an incompressible flow a uniform pressure moves nothing; in SPH it does, through the
//! symmetric pressure term of Eq. (12) over an uneven neighbourhood, and with P0 = 0 the
//! suction behind a body lets its fluid neighbours clump onto it (the tensile instability).
//! A P0 above the largest suction keeps every pressure positive (Adami, Hu & Adams 2013 use
//! P0 = ρ0 c²; here it enters the momentum equation, unlike `fluid.background_pressure`).

/// Pressure [Pa] from density `rho` [kg/m³], with the offset `p0` [Pa].
#[inline(always)]
pub fn pressure(rho: f64, rho0: f64, c2: f64, p0: f64) -> f64 {
    c2 * (rho - rho0) + p0
}

/// Density [kg/m³] from pressure `p` [Pa] (the inverse of [`pressure`]).
#[inline(always)]
pub fn density(p: f64, rho0: f64, c2: f64, p0: f64) -> f64 {
    rho0 + (p - p0) / c2
}

#[cfg(test)]
mod tests {
    #[test]
    fn inverse() {
        for p0 in [0.0, 2.5e3] {
            let p = super::pressure(1001.5, 1000.0, 1e4, p0);
            assert!((p - 1.5e4 - p0).abs() < 1e-9, "P0 = {p0}: {p}");
            assert!((super::density(p, 1000.0, 1e4, p0) - 1001.5).abs() < 1e-12);
        }
    }
}
