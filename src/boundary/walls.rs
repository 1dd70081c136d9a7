//! Solid walls at y = 0 and y = H. Two treatments, chosen by the case key `walls.model`:
//!
//! **`mirror` (default): mirror (ghost) particles**, the "virtual particles of type II" of
//! Liu & Liu (2003, the paper's ref. [21]) after Libersky et al. (1993). A fluid particle a
//! within the support 2h of a wall interacts, in addition to its fluid neighbours, with the
//! mirror images b' of the fluid particles b near it: b' sits at (x_b, −y_b) (bottom wall) or
//! (x_b, 2H − y_b) (top wall) with b's mass and density and
//!
//! * pressure p_b' = p_b + ρ_b g_y (y_b' − y_b) (mirror plus the hydrostatic change, so the
//!   pressure gradient normal to the wall balances g_y) — this keeps fluid out;
//! * in the continuity equation (9) the reflected velocity (u_x, −u_y): impermeable wall;
//! * in the viscous term of Eq. (12) the no-slip velocity −u, so that u = 0 on the wall
//!   (`walls.image_velocity = "mirror"`, the paper's); or, with `"balance"`, the streamwise
//!   image velocity −u_b − (f/ν) d_b² (d_b the distance of b from the wall, f the outer
//!   flow's acceleration along the wall), which continues the velocity profile through the
//!   wall to second order: at a no-slip wall u = 0 at all times, so the momentum equation
//!   there reads 0 = f + ν ∂²u/∂y² (f = g_x − (1/ρ)∂p/∂x), and u(−d) = −u(d) + u_yy(0) d².
//!   The mirror image has u_yy(0) = 0, which an accelerated channel's wall layer does not
//!   (docs/fluid-fidelity.md, "A wall image from the wall's momentum balance");
//! * in Eq. (13) the factor `cohesion.with_walls` (1 by default), so that a particle next to
//!   a wall sees the same balanced neighbourhood as in the bulk.
//!
//! The images move with the fluid, so a fluid row sliding along the wall always sees the same
//! image row: the wall is perfectly smooth. At rest on the initial lattice the images are
//! exactly where wall particles would be.
//!
//! **`particles`: fixed wall particles** with the generalized wall boundary condition of
//! Adami, Hu & Adams (2012, JCP 231, 7057), docs/method.md §2.4, on `walls.rows` lattice
//! rows at y = −(k−½)dx and H + (k−½)dx. Every step each wall particle w takes from its fluid
//! neighbours f: p_w = [Σ_f p_f W_wf + (g − a_w)·Σ_f ρ_f r_wf W_wf] / Σ_f W_wf, ρ_w = ρ0 + p_w/c²,
//! and the ghost velocity 2u_w − ũ_w, ũ_w = Σ_f u_f W_wf / Σ_f W_wf, for the viscous term; the
//! continuity equation uses the actual wall velocity (zero). With the paper's h = dx this wall
//! is corrugated for a fluid row sliding over it: its density, and so its pressure, oscillates
//! with the wall lattice, and the wall force and the near-wall velocities of the channel at
//! dx = 2 mm swing far beyond the laminar values (see the README); it is kept for comparison.

use crate::fluid::{eos, FluidModel};
use crate::kernel::CubicSpline;
use crate::neighbors::CellGrid;
use crate::particles::{Kind, Particles};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Wall treatment (case key `walls.model`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WallModel {
    /// Mirror images of the fluid (default).
    Mirror,
    /// Fixed wall particles with the Adami et al. (2012) boundary condition.
    Particles,
}

/// The streamwise velocity of a mirror image in the viscous term (case key
/// `walls.image_velocity`; the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ImageVelocity {
    /// −u_b (the paper's no-slip mirror, default).
    Mirror,
    /// −u_b − (f/ν) d_b²: the profile continued with the wall's momentum balance.
    Balance,
}

/// The mirror walls' geometry (defined with it).
pub use super::mirror::MirrorWalls;

/// Per-particle boundary state written by [`update_wall_states`].
#[derive(Debug, Clone, Copy, Default)]
pub struct WallState {
    pub p: f64,
    pub rho: f64,
    pub visc_vx: f64,
    pub visc_vy: f64,
}

/// The kernel-weighted sums over the fluid particles b within the support of a particle a
/// that Adami, Hu & Adams (2012, Eq. 27) extrapolate a boundary particle's state from: used for
/// the wall particles here and for the fiber particles by `fiber::pressure::from_fluid`.
#[derive(Debug, Clone, Copy, Default)]
pub struct FluidAround {
    /// Σ W_ab [1/m²].
    pub w: f64,
    /// Σ p_b W_ab.
    pub pw: f64,
    /// Σ ρ_b r_ab W_ab, r_ab = r_a − r_b (x, y).
    pub rx: f64,
    pub ry: f64,
    /// Σ u_b W_ab (x, y).
    pub ux: f64,
    pub uy: f64,
}

impl FluidAround {
    /// The sums around particle `a` over its fluid neighbours in `grid` (the neighbour grid of
    /// the current storage order), in the grid's order.
    pub fn sum(k: &CubicSpline, grid: &CellGrid, p: &Particles, a: usize) -> Self {
        let mut s = Self::default();
        grid.for_each_neighbor(a, &p.x, &p.y, |b, dx, dy, r2| {
            if p.kind[b] != Kind::Fluid {
                return;
            }
            let w = k.w(r2.sqrt());
            s.w += w;
            s.pw += p.p[b] * w;
            s.rx += p.rho[b] * dx * w;
            s.ry += p.rho[b] * dy * w;
            s.ux += p.vx[b] * w;
            s.uy += p.vy[b] * w;
        });
        s
    }

    /// The extrapolated pressure p_a = (Σ p_b W_ab + g·Σ ρ_b r_ab W_ab) / Σ W_ab [Pa] with the
    /// acceleration `g` [m/s²] (Adami et al.'s g − a_w); `None` without fluid neighbours.
    pub fn pressure(&self, g: (f64, f64)) -> Option<f64> {
        (self.w > 0.0).then(|| (self.pw + g.0 * self.rx + g.1 * self.ry) / self.w)
    }
}

/// Updates the pressure, density and viscous (ghost) velocity of every wall particle from the
/// fluid around it, and the viscous velocity of fluid particles (their own velocity).
/// `g` is the body force [m/s²] at the current time; `buf` is scratch space.
pub fn update_wall_states(
    m: &FluidModel,
    grid: &CellGrid,
    p: &mut Particles,
    g: (f64, f64),
    buf: &mut Vec<WallState>,
) {
    buf.resize(p.len(), WallState::default());
    {
        let p = &*p;
        let k = &m.kernel;
        buf.par_iter_mut()
            .enumerate()
            .with_min_len(512)
            .for_each(|(a, o)| {
                if p.kind[a] != Kind::Wall {
                    *o = WallState {
                        p: p.p[a],
                        rho: p.rho[a],
                        visc_vx: p.vx[a],
                        visc_vy: p.vy[a],
                    };
                    return;
                }
                let s = FluidAround::sum(k, grid, p, a);
                let (uwx, uwy) = (p.vx[a], p.vy[a]);
                *o = if let Some(pw) = s.pressure(g) {
                    WallState {
                        p: pw,
                        rho: eos::density(pw, m.rho0, m.c2, m.p0),
                        visc_vx: 2.0 * uwx - s.ux / s.w,
                        visc_vy: 2.0 * uwy - s.uy / s.w,
                    }
                } else {
                    WallState {
                        p: m.p0,
                        rho: m.rho0,
                        visc_vx: uwx,
                        visc_vy: uwy,
                    }
                };
            });
    }
    let b = &*buf;
    (
        &mut p.p,
        &mut p.rho,
        &mut p.visc_vx,
        &mut p.visc_vy,
        &p.kind,
        &mut p.p_over_rho2,
        &mut p.inv_rho,
    )
        .into_par_iter()
        .enumerate()
        .with_min_len(4096)
        .for_each(|(i, (pp, rho, vx, vy, kind, por2, irho))| {
            let s = b[i];
            if *kind == Kind::Wall {
                *pp = s.p;
                *rho = s.rho;
                *irho = 1.0 / s.rho;
                *por2 = s.p * *irho * *irho;
            }
            *vx = s.visc_vx;
            *vy = s.visc_vy;
        });
}
