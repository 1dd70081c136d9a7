//! Time integration: kick–drift–kick velocity Verlet with one force evaluation per step, and
//! the time-step criteria.
//!
//! The density ρ, whose rate (Eq. 9) depends on the velocities, is advanced like a position,
//! and the velocity like a momentum, so that the acoustic (ρ, u) oscillation is integrated by
//! the leapfrog and is neutrally stable (a predictor–corrector of Heun type is not: it grows
//! grid-scale sound waves by ≈ (ωΔt)⁴/8 per step, which destroyed the `demo` channel at
//! t ≈ 0.1 s). With a^n from the previous step, one step of size Δt is
//!
//! 1. kick    v^{n+½} = v^n + ½Δt a^n;  drift  x^{n+1} = x^n + Δt v^{n+½}
//! 2. density ρ^{n+1} = ρ^n + Δt ρ̇(x^{n+½}, v^{n+½}): Eq. (9) with the half-step velocities at
//!    the mid-step pair geometry r_ab^{n+½} = r_ab^{n+1} − ½Δt u_ab^{n+½}
//! 3. forces  a^{n+1} = a(x^{n+1}, ρ^{n+1}, v*, t^{n+1}) with v* = v^{n+½} + ½Δt a^n predicting
//!    v^{n+1} for the viscous term
//! 4. kick    v^{n+1} = v^{n+½} + ½Δt a^{n+1}
//!
//! For the pressure and interparticle forces this is velocity Verlet (second order,
//! symplectic); the predictor keeps the viscous term second order. It costs two pair loops
//! per step (continuity, then momentum).
//!
//! Time-step criteria (Morris et al. 1997; docs/method.md §4):
//! acoustic Δt ≤ cfl·h/(c + |u|max), viscous Δt ≤ viscous_number·h²/ν,
//! force Δt ≤ force_number·√(h/|a|max); fibers Δt ≤ ½·min(√(m r⁰/EA), 2/ω_bending)
//! ([`crate::fiber::stable_dt`]).

use crate::case::{Case, DtLimit, DtSetting};

/// The acoustic limit cfl·h/(c + |u|max) [s] (h [m], c and |u|max [m/s]).
pub fn acoustic_limit(cfl: f64, h: f64, c: f64, vmax: f64) -> f64 {
    cfl * h / (c + vmax)
}

/// The time-step controller.
#[derive(Debug, Clone, Copy)]
pub struct DtControl {
    setting: DtSetting,
    fluid: bool,
    fiber: f64,
    cfl: f64,
    viscous: f64,
    force_number: f64,
    h: f64,
    c: f64,
}

impl DtControl {
    /// The controller of a case.
    pub fn new(case: &Case) -> Self {
        Self {
            setting: case.time.dt,
            fluid: case.fluid.enabled,
            fiber: case.fiber_dt_limit(),
            cfl: case.time.cfl,
            viscous: case.time.viscous_number * case.h() * case.h()
                / (case.fluid.viscosity / case.fluid.density),
            force_number: case.time.force_number,
            h: case.h(),
            c: case.fluid.sound_speed,
        }
    }

    /// The limits for the current maximum speed `vmax` [m/s] and acceleration `amax` [m/s²]:
    /// (acoustic, viscous, force, fiber) [s]; the fluid's are ∞ without fluid.
    pub fn limits(&self, vmax: f64, amax: f64) -> (f64, f64, f64, f64) {
        let (acoustic, viscous) = if self.fluid {
            (acoustic_limit(self.cfl, self.h, self.c, vmax), self.viscous)
        } else {
            (f64::INFINITY, f64::INFINITY)
        };
        let force = if amax > 0.0 {
            self.force_number * (self.h / amax).sqrt()
        } else {
            f64::INFINITY
        };
        (acoustic, viscous, force, self.fiber)
    }

    /// The next time step and which criterion sets it.
    pub fn next(&self, vmax: f64, amax: f64) -> (f64, DtLimit) {
        match self.setting {
            DtSetting::Fixed(dt) => (dt, DtLimit::Fixed),
            DtSetting::Auto(_) => {
                let (a, v, f, b) = self.limits(vmax, amax);
                DtLimit::pick(a, v, f, b)
            }
        }
    }
}
