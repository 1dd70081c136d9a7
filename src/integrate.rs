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
//! per step (continuity, then momentum). The per-particle stages are [`kick_drift`] (1),
//! [`advance_density`] (2, after the continuity pass) and [`kick`] (4, with the porous
//! damping and the guards); [`crate::sim::Simulation::step`] puts them together with the
//! neighbor search and the pair passes.
//!
//! Time-step criteria (Morris et al. 1997; docs/method.md §4):
//! acoustic Δt ≤ cfl·h/(c + |u|max), viscous Δt ≤ viscous_number·h²/ν,
//! force Δt ≤ force_number·√(h/|a|max); fibers Δt ≤ ½·min(√(m r⁰/EA), 2/ω_bending)
//! ([`crate::fiber::stable_dt`]).

use crate::boundary::periodic::wrap;
use crate::boundary::porous::PorousLayer;
use crate::case::{Case, DtLimit, DtSetting};
use crate::error::Breach;
use crate::fluid::{eos, rates::Rate};
use crate::neighbors::pairs::{displacement, Moved};
use crate::particles::{Kind, Particles};
use crate::sim::reflect_at_walls;
use rayon::prelude::*;

/// Particles per task of the per-particle passes of a step (each task a plain loop). The
/// passes are per particle (with only max and min reductions), so the split does not change
/// the results; 1024 measured best on the 9,000-particle demo on 2 threads (2048, 4096 and two
/// tasks per thread were 10–40 % slower in these passes).
pub const CHUNK: usize = 1024;

/// Stage 1: kick v^{n+½} = v^n + ½Δt a^n and drift x^{n+1} = x^n + Δt v^{n+½} (x wrapped
/// into the period `length`) of every fluid and fiber particle; a fluid particle the drift
/// takes through a wall at y = 0 or `reflect` = H is reflected back (position and normal
/// velocity). Returns how far the particles are from `origin`, the positions the pair list
/// was built at with the periodic `shift` of its fluid ([`Moved`]); infinitely far when there
/// is no list for these particles. With `fibers` false the fiber particles are left alone
/// (their sub-stepped part of the step is [`crate::fiber::chains::Fibers::subcycle`]).
pub fn kick_drift(
    p: &mut Particles,
    dt: f64,
    length: f64,
    reflect: Option<f64>,
    origin: (&[f64], &[f64]),
    shift: f64,
    fibers: bool,
) -> Moved {
    let (x0, y0) = origin;
    let listed = x0.len() == p.x.len();
    let chunk = CHUNK;
    // Chunks with a plain loop each: the per-chunk state stays in registers.
    let moved = (
        p.x.par_chunks_mut(chunk),
        p.y.par_chunks_mut(chunk),
        p.vx.par_chunks_mut(chunk),
        p.vy.par_chunks_mut(chunk),
        p.ax.par_chunks(chunk),
        p.ay.par_chunks(chunk),
        p.kind.par_chunks(chunk),
    )
        .into_par_iter()
        .enumerate()
        .map(|(c, (xs, ys, vxs, vys, axs, ays, kinds))| {
            let mut m = Moved::NONE;
            let base = c * chunk;
            for k in 0..xs.len() {
                if kinds[k] == Kind::Wall || (!fibers && kinds[k] == Kind::Fiber) {
                    continue;
                }
                vxs[k] += 0.5 * dt * axs[k];
                vys[k] += 0.5 * dt * ays[k];
                xs[k] = wrap(xs[k] + dt * vxs[k], length);
                ys[k] += dt * vys[k];
                if let Some(height) = reflect {
                    if kinds[k] == Kind::Fluid {
                        (ys[k], vys[k]) = reflect_at_walls(ys[k], vys[k], height);
                    }
                }
                if listed {
                    let i = base + k;
                    let (dx, dy) = displacement(xs[k], ys[k], x0[i], y0[i], length);
                    if kinds[k] == Kind::Fluid {
                        m.add_fluid(dx, dy, shift);
                    } else {
                        m.add_other(dx, dy);
                    }
                }
            }
            m
        })
        // Max and min only: the same result on any number of threads.
        .reduce(|| Moved::NONE, Moved::join);
    if listed {
        moved
    } else {
        Moved {
            fluid2: f64::INFINITY,
            ..Moved::NONE
        }
    }
}

/// Stage 2 (after the density rates `drho` of Eq. 9): ρ^{n+1} = ρ^n + Δt ρ̇ and the pressure
/// of Eq. (11) for the SPH particles (fluid and fiber), and the predictor v* = v^{n+½} + ½Δt a^n
/// for the velocity-dependent terms; the per-particle 1/ρ and P/ρ² of every particle (wall
/// particles keep their ρ and p: Adami walls set both later).
/// `p0` is the pressure offset of [`eos::pressure`] [Pa].
pub fn advance_density(p: &mut Particles, drho: &[f64], dt: f64, rho0: f64, c2: f64, p0: f64) {
    let chunk = CHUNK;
    (
        p.rho.par_chunks_mut(chunk),
        p.p.par_chunks_mut(chunk),
        p.vx.par_chunks_mut(chunk),
        p.vy.par_chunks_mut(chunk),
        p.p_over_rho2.par_chunks_mut(chunk),
        p.inv_rho.par_chunks_mut(chunk),
        p.ax.par_chunks(chunk),
        p.ay.par_chunks(chunk),
        p.kind.par_chunks(chunk),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(c, (rho, pp, vx, vy, por2, irho, ax, ay, kind))| {
            let d = &drho[c * chunk..c * chunk + rho.len()];
            for k in 0..rho.len() {
                if kind[k] == Kind::Wall {
                    irho[k] = 1.0 / rho[k];
                    por2[k] = pp[k] * irho[k] * irho[k];
                    continue;
                }
                rho[k] += dt * d[k];
                pp[k] = eos::pressure(rho[k], rho0, c2, p0);
                irho[k] = 1.0 / rho[k];
                por2[k] = pp[k] * irho[k] * irho[k];
                vx[k] += 0.5 * dt * ax[k];
                vy[k] += 0.5 * dt * ay[k];
            }
        });
}

/// What the guards of a step hold: ρ within [`density_min`, `density_max`] [kg/m³], fluid
/// particles within 0 ≤ y ≤ `height` [m], everything finite.
#[derive(Debug, Clone, Copy)]
pub struct Guards {
    pub density_min: f64,
    pub density_max: f64,
    pub rho0: f64,
    pub height: f64,
}

/// The largest speed and acceleration after a step, squared [m²/s², m²/s⁴].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extremes {
    pub v2: f64,
    pub a2: f64,
}

/// Stage 4: the kick v^{n+1} = v* + ½Δt (a^{n+1} − a^n) with the new accelerations `rates`
/// (which become a^n of the next step), the implicit damping of u_y in the porous layer
/// (Eq. 23), and the guards. Returns the extremes for the next time step, or the breach of
/// the particle with the smallest id (its index, and what it breached): the same particle on
/// any number of threads.
pub fn kick(
    p: &mut Particles,
    rates: &[Rate],
    dt: f64,
    porous: Option<&PorousLayer>,
    guards: Guards,
) -> Result<Extremes, (usize, Breach)> {
    let chunk = CHUNK;
    let Guards {
        density_min: dmin,
        density_max: dmax,
        rho0,
        height,
    } = guards;
    let (xs, ys, ids) = (&p.x, &p.y, &p.id);
    // Per chunk: max |v|², max |a|², the breach of the smallest particle id.
    type Bad = Option<(u32, usize, Breach)>;
    let first = |a: Bad, b: Bad| match (a, b) {
        (Some(x), Some(y)) => Some(if x.0 <= y.0 { x } else { y }),
        (x, None) => x,
        (None, y) => y,
    };
    let (v2, a2, bad) = (
        p.vx.par_chunks_mut(chunk),
        p.vy.par_chunks_mut(chunk),
        p.ax.par_chunks_mut(chunk),
        p.ay.par_chunks_mut(chunk),
        p.rho.par_chunks(chunk),
        p.kind.par_chunks(chunk),
    )
        .into_par_iter()
        .enumerate()
        .map(|(c, (vx, vy, ax, ay, rho, kind))| {
            let base = c * chunk;
            let (mut v2, mut a2, mut bad): (f64, f64, Bad) = (0.0, 0.0, None);
            for k in 0..vx.len() {
                if kind[k] == Kind::Wall {
                    continue;
                }
                let i = base + k;
                let r = &rates[i];
                let fluid = kind[k] == Kind::Fluid;
                vx[k] += 0.5 * dt * (r.ax - ax[k]);
                vy[k] += 0.5 * dt * (r.ay - ay[k]);
                (ax[k], ay[k]) = (r.ax, r.ay);
                if let Some(layer) = porous {
                    if fluid && layer.contains(xs[i]) {
                        vy[k] = layer.damp(vy[k], vx[k].hypot(vy[k]), dt);
                    }
                }
                let y = ys[i];
                let breach = if !(xs[i].is_finite()
                    && y.is_finite()
                    && vx[k].is_finite()
                    && vy[k].is_finite()
                    && rho[k].is_finite())
                {
                    Some(Breach::NonFinite)
                } else if !(rho[k] >= dmin && rho[k] <= dmax) {
                    Some(Breach::DensityOutOfBand {
                        ratio: rho[k] / rho0,
                    })
                } else if fluid && !(y >= 0.0 && y <= height) {
                    Some(Breach::CrossedWall { y })
                } else {
                    None
                };
                if let Some(b) = breach {
                    bad = first(bad, Some((ids[i], i, b)));
                }
                v2 = v2.max(vx[k] * vx[k] + vy[k] * vy[k]);
                a2 = a2.max(r.ax * r.ax + r.ay * r.ay);
            }
            (v2, a2, bad)
        })
        .reduce(
            || (0.0, 0.0, None),
            |a, b| (f64::max(a.0, b.0), f64::max(a.1, b.1), first(a.2, b.2)),
        );
    match bad {
        Some((_, i, breach)) => Err((i, breach)),
        None => Ok(Extremes { v2, a2 }),
    }
}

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
            fiber: case.fiber_step_limit(),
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
