//! The fluid pair loop: Eqs. (9), (12) and (13) composed for every fluid particle.
//!
//! Gather form: each fluid particle sums over its own neighbors, so the loop is race-free under
//! rayon and its result does not depend on the thread count. With mirror walls
//! ([`crate::boundary::walls`]) a fluid particle within the support of a wall also sums over
//! the mirror images of the fluid particles near it, found by a neighbor query at its own
//! mirror point.

use super::{continuity, momentum, FluidModel};
use crate::neighbors::CellGrid;
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Acceleration du/dt [m/s²] of one particle from one force evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Rate {
    pub ax: f64,
    pub ay: f64,
}

/// Which neighbors a pair sum includes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Partners {
    /// All neighbors (the equations of motion).
    All,
    /// Only walls: wall particles or mirror images (the wall-force diagnostic).
    WallsOnly,
}

/// What particle a sees of a neighbour b (a real particle or a mirror image).
#[derive(Clone, Copy)]
struct Partner {
    mass: f64,
    rho: f64,
    p: f64,
    /// Velocity in the continuity equation (9).
    cont_vx: f64,
    cont_vy: f64,
    /// Velocity in the viscous term of Eq. (12).
    visc_vx: f64,
    visc_vy: f64,
    /// Factor on Eq. (13).
    cohesion: f64,
}

/// Per-particle constants of a, computed once.
struct Own {
    vx: f64,
    vy: f64,
    rho: f64,
    mass: f64,
    p_over_rho2: f64,
}

/// Eq. (9) for one pair at mid-step positions: (dx, dy) = r_a − r_b at the end of the drift,
/// moved back by half a step with the pair's relative velocity.
#[inline(always)]
fn density_pair(m: &FluidModel, a: &Own, b: &Partner, dx: f64, dy: f64, half_dt: f64) -> f64 {
    let (dux, duy) = (a.vx - b.cont_vx, a.vy - b.cont_vy);
    let (hx, hy) = (dx - half_dt * dux, dy - half_dt * duy);
    let r = (hx * hx + hy * hy).sqrt();
    if r <= 0.0 {
        return 0.0;
    }
    let f = m.kernel.dw_dr(r) / r;
    continuity::density_rate(b.mass, dux, duy, hx, hy, f)
}

#[inline(always)]
fn pair<const COHESION: bool>(
    m: &FluidModel,
    a: &Own,
    b: &Partner,
    dx: f64,
    dy: f64,
    r2: f64,
    acc: &mut Rate,
) {
    let r = r2.sqrt();
    let f = m.kernel.dw_dr(r) / r;
    // Eq. (12): pressure and viscous terms.
    let pc = momentum::pressure_coef(b.mass, a.p_over_rho2, b.p, b.rho, f);
    let vc = momentum::viscous_coef(b.mass, 2.0 * m.mu, a.rho, b.rho, r2, m.eta2, f);
    acc.ax += pc * dx + vc * (a.vx - b.visc_vx);
    acc.ay += pc * dy + vc * (a.vy - b.visc_vy);
    // Eq. (13): F^I_ab / m_a.
    if COHESION {
        if let Some(c) = &m.cohesion {
            let cc = c.accel_coef(a.mass, b.mass, r) * b.cohesion;
            acc.ax += cc * dx;
            acc.ay += cc * dy;
        }
    }
}

fn own(p: &Particles, a: usize) -> Own {
    Own {
        vx: p.vx[a],
        vy: p.vy[a],
        rho: p.rho[a],
        mass: p.mass[a],
        p_over_rho2: p.p[a] / (p.rho[a] * p.rho[a]),
    }
}

/// Calls `f(partner, dx, dy, r2)` for every neighbour of fluid particle a: real particles
/// (only wall particles for [`Partners::WallsOnly`]) and, with mirror walls, the mirror
/// images of the fluid particles near a wall. (dx, dy) = r_a − r_b, r2 = |r_a − r_b|².
#[inline(always)]
fn for_each_partner(
    m: &FluidModel,
    grid: &CellGrid,
    p: &Particles,
    a: usize,
    partners: Partners,
    mut f: impl FnMut(&Partner, f64, f64, f64),
) {
    grid.for_each_neighbor(a, &p.x, &p.y, |b, dx, dy, r2| {
        if partners == Partners::WallsOnly && p.kind[b] != Kind::Wall {
            return;
        }
        let partner = Partner {
            mass: p.mass[b],
            rho: p.rho[b],
            p: p.p[b],
            cont_vx: p.vx[b],
            cont_vy: p.vy[b],
            visc_vx: p.visc_vx[b],
            visc_vy: p.visc_vy[b],
            cohesion: p.cohesion[b],
        };
        f(&partner, dx, dy, r2);
    });
    if let Some(w) = &m.mirror {
        let (xa, ya) = (p.x[a], p.y[a]);
        let support = m.kernel.support();
        // Bottom wall y = 0: images at (x_b, −y_b); top wall y = H: at (x_b, 2H − y_b).
        for (near, wall_y) in [(ya < support, 0.0), (ya > w.height - support, w.height)] {
            if !near {
                continue;
            }
            grid.for_each_near(xa, 2.0 * wall_y - ya, &p.x, &p.y, |b, dx, dyq, r2| {
                if p.kind[b] != Kind::Fluid {
                    return;
                }
                let partner = Partner {
                    mass: p.mass[b],
                    rho: p.rho[b],
                    // Hydrostatic correction for g_y: p(y') = p_b + ρ_b g_y (y' − y_b).
                    p: p.p[b] + 2.0 * p.rho[b] * w.g_y * (wall_y - p.y[b]),
                    cont_vx: p.vx[b],
                    cont_vy: -p.vy[b],
                    visc_vx: -p.vx[b],
                    visc_vy: -p.vy[b],
                    cohesion: w.cohesion,
                };
                // r_a − r_image = (dx, −dyq) with dyq = y_query − y_b.
                f(&partner, dx, -dyq, r2);
            });
        }
    }
}

/// Acceleration of fluid particle `a` from its neighbors (Eqs. 12 and 13, without the body
/// force).
#[inline(always)]
pub fn fluid_particle_rate<const COHESION: bool>(
    m: &FluidModel,
    grid: &CellGrid,
    p: &Particles,
    a: usize,
    partners: Partners,
) -> Rate {
    let own = own(p, a);
    let mut acc = Rate::default();
    for_each_partner(m, grid, p, a, partners, |b, dx, dy, r2| {
        pair::<COHESION>(m, &own, b, dx, dy, r2, &mut acc)
    });
    acc
}

/// dρ/dt of every fluid particle by Eq. (9) into `out` [kg/(m³ s)] (zero for others), with
/// the current velocities and the pair geometry moved back by `half_dt` [s] along them (the
/// mid-step positions of the integrator, see [`crate::integrate`]).
pub fn compute_density_rates(
    m: &FluidModel,
    grid: &CellGrid,
    p: &Particles,
    half_dt: f64,
    out: &mut Vec<f64>,
) {
    out.resize(p.len(), 0.0);
    out.par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .for_each(|(a, o)| {
            *o = 0.0;
            if p.kind[a] != Kind::Fluid {
                return;
            }
            let own = own(p, a);
            let mut d = 0.0;
            for_each_partner(m, grid, p, a, Partners::All, |b, dx, dy, _| {
                d += density_pair(m, &own, b, dx, dy, half_dt);
            });
            *o = d;
        });
}

/// Evaluates the rates of every fluid particle into `out` (others get zero), adding the body
/// force `g` [m/s²].
pub fn compute_rates(
    m: &FluidModel,
    grid: &CellGrid,
    p: &Particles,
    g: (f64, f64),
    out: &mut Vec<Rate>,
) {
    out.resize(p.len(), Rate::default());
    let with_cohesion = m.cohesion.is_some();
    out.par_iter_mut()
        .enumerate()
        .with_min_len(256)
        .for_each(|(a, o)| {
            if p.kind[a] != Kind::Fluid {
                *o = Rate::default();
                return;
            }
            let mut r = if with_cohesion {
                fluid_particle_rate::<true>(m, grid, p, a, Partners::All)
            } else {
                fluid_particle_rate::<false>(m, grid, p, a, Partners::All)
            };
            r.ax += g.0;
            r.ay += g.1;
            *o = r;
        });
}

/// Total force [N per m of depth] that the fluid exerts on the walls: minus the sum over fluid
/// particles of m_a times their acceleration due to the walls (wall particles or mirror
/// images); each pair term is antisymmetric, so this is the walls' share of the momentum
/// balance.
pub fn wall_force(m: &FluidModel, grid: &CellGrid, p: &Particles) -> (f64, f64) {
    let mut fx = 0.0;
    let mut fy = 0.0;
    for a in 0..p.len() {
        if p.kind[a] != Kind::Fluid {
            continue;
        }
        let r = fluid_particle_rate::<true>(m, grid, p, a, Partners::WallsOnly);
        fx -= p.mass[a] * r.ax;
        fy -= p.mass[a] * r.ay;
    }
    (fx, fy)
}
