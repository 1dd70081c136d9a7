//! The fiber particles' pressure in Eq. (12) (case key `fluid.fiber_pressure`).
//!
//! The paper's section on the fluid–fiber interaction (its Eqs. 19–22) is lost; what survives
//! says that fiber particles interact with fluid particles as SPH particles do. Two readings:
//!
//! * [`FiberPressure::Continuity`]: a fiber particle is a full SPH particle, its density
//!   integrated by Eq. (9) over all its neighbours and its pressure by Eq. (11).
//! * [`FiberPressure::Fluid`] (default): a fiber particle's pressure is that of the fluid
//!   around it, extrapolated as Adami, Hu & Adams (2012, Eq. 27) do for wall particles,
//!
//!   p_a = (Σ_b p_b W_ab + g·Σ_b ρ_b r_ab W_ab) / Σ_b W_ab, over the fluid particles b,
//!
//!   with r_ab = r_a − r_b and g the body force; its density follows from Eq. (11) inverted.
//!   Adami et al.'s term is (g − a_w) with a_w the wall's prescribed acceleration; a fiber
//!   particle's own acceleration is set by this very pressure, and with it in the term the
//!   coupled 3.3 cm case at dx = 2 mm diverged at t = 0.163 s (its drag swinging between −2
//!   and +8 N/m within a millisecond), so it is left out (the g term is at most ρ |g| 2h,
//!   20 Pa at dx = 1 mm). PySPH's bead chain takes its fiber pressure from the fluid this
//!   way (Meyer et al. 2020).
//!
//! Why it matters: a fiber particle integrating Eq. (9) is not a material point of the fluid.
//! It holds its place while the fluid streams past, and its density drifts below that of the
//! fluid around it: in the paper's scheme at dx = 2 mm its mean pressure is −0.2 / −1.8 /
//! −13.5 kPa at t = 0.1 / 0.3 / 0.5 s where the fluid around it is at +0.1 / +1.0 / +8.8 kPa,
//! and at dx = 1 mm near t = 1 s −30 to −80 kPa (single particles to −170 kPa) against +10 to
//! +40 kPa. Its pressure then enters the fiber's drag through the unevenness of its
//! neighbourhood, as one of two large, nearly cancelling parts (docs/fluid-fidelity.md,
//! "The fiber particles' own pressure").
//!
//! Why the default is [`FiberPressure::Fluid`]: with it the 3.3 / 5.0 / 8.0 cm cases at
//! dx = 1 mm reach u_mean(1.0 s) = 1.370 / 1.462 / 1.570 m/s, 2.3–2.4 % below the paper's
//! captions (the rest is the walls' excess friction), where with their own pressure the 3.3 cm
//! case was 4.5 % and the 8.0 cm one 14.6 % short; the paper's own text for this is lost.

use crate::boundary::walls::FluidAround;
use crate::fluid::{eos, FluidModel};
use crate::neighbors::CellGrid;
use crate::particles::{Kind, Particles};
use serde::{Deserialize, Serialize};

/// Where a fiber particle's pressure comes from (case key `fluid.fiber_pressure`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FiberPressure {
    /// Its own density by Eq. (9), its pressure by Eq. (11).
    Continuity,
    /// The fluid's around it, extrapolated as for an Adami wall particle (the module docs;
    /// default).
    #[default]
    Fluid,
}

/// Sets the pressure, density, 1/ρ and P/ρ² of every fiber particle of `p` from the fluid
/// particles within its kernel support ([`FiberPressure::Fluid`]), with the body force `g`
/// [m/s²]. A fiber particle with no fluid neighbour keeps its state. `grid` must be the
/// neighbour grid of the current storage order (its cells reach the pair list's cutoff;
/// pairs beyond the kernel support get W = 0). Serial over the fiber particles, in storage
/// order (the same on any number of threads).
pub fn from_fluid(m: &FluidModel, grid: &CellGrid, p: &mut Particles, g: (f64, f64)) {
    let (rho0, c2, p0) = (m.rho0, m.c2, m.p0);
    for a in 0..p.len() {
        if p.kind[a] != Kind::Fiber {
            continue;
        }
        let Some(pa) = FluidAround::sum(&m.kernel, grid, p, a).pressure(g) else {
            continue;
        };
        p.p[a] = pa;
        p.rho[a] = eos::density(pa, rho0, c2, p0);
        p.refresh_derived(a);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbors::pairs::PairBands;
    use crate::particles::PermuteScratch;

    const DX: f64 = 1e-3;
    const RHO0: f64 = 1000.0;
    const C: f64 = 100.0;

    /// A 20 × 20 lattice of fluid at pressure `fluid_p(x, y)` (rows with `j < rows` only), a
    /// fiber particle at lattice site (10, 10) in place of the fluid one, its own density
    /// 3 % low (−300 kPa); sorted into a grid. Returns the particles, the grid and the fiber's index.
    fn lattice(
        rows: usize,
        fluid_p: impl Fn(f64, f64) -> f64,
    ) -> (FluidModel, Particles, CellGrid, usize) {
        lattice_where(|_, j| j < rows, fluid_p)
    }

    /// [`lattice`] with fluid at the sites (i, j) where `keep(i, j)`.
    fn lattice_where(
        keep: impl Fn(usize, usize) -> bool,
        fluid_p: impl Fn(f64, f64) -> f64,
    ) -> (FluidModel, Particles, CellGrid, usize) {
        let m = FluidModel::new(DX, RHO0, C, 1e-3, None);
        let mut p = Particles::default();
        for i in 0..20 {
            for j in 0..20 {
                if (i, j) == (10, 10) || !keep(i, j) {
                    continue;
                }
                let (x, y) = ((i as f64 + 0.5) * DX, (j as f64 + 0.5) * DX);
                let rho = eos::density(fluid_p(x, y), RHO0, C * C, 0.0);
                p.push(Kind::Fluid, x, y, RHO0 * DX * DX, rho, 1.0);
            }
        }
        // Its own density 3 % low: −300 kPa by Eq. (11).
        p.push(
            Kind::Fiber,
            10.5 * DX,
            10.5 * DX,
            RHO0 * DX * DX,
            0.97 * RHO0,
            0.0,
        );
        let pairs = PairBands::new(m.kernel.support(), 0.2 * DX);
        let mut grid = CellGrid::new(20.0 * DX, 0.0, 20.0 * DX, pairs.cutoff(), 1);
        let perm = grid.sort(&p.x, &p.y).unwrap().to_vec();
        p.permute(&perm, &mut PermuteScratch::default());
        // The sort does not carry the pressures: Eq. (11) again, as a step does.
        for i in 0..p.len() {
            p.p[i] = eos::pressure(p.rho[i], RHO0, C * C, 0.0);
            p.refresh_derived(i);
        }
        let a = (0..p.len()).find(|&i| p.kind[i] == Kind::Fiber).unwrap();
        (m, p, grid, a)
    }

    /// In fluid whose pressure rises linearly in y the fiber particle takes the fluid's
    /// pressure at its place (the weights are symmetric about it), whatever its own was, and
    /// its density, 1/ρ and P/ρ² follow by Eq. (11).
    #[test]
    fn a_fiber_particle_takes_the_pressure_of_the_fluid_around_it() {
        let (p1, k) = (2.0e3, 4.0e5);
        let (m, mut p, grid, a) = lattice(20, |_, y| p1 + k * y);
        from_fluid(&m, &grid, &mut p, (0.0, 0.0));
        let want = p1 + k * 10.5 * DX;
        assert!(
            (p.p[a] - want).abs() < 1e-9 * want,
            "{} against {want} Pa",
            p.p[a]
        );
        let rho = eos::density(want, RHO0, C * C, 0.0);
        assert!((p.rho[a] - rho).abs() < 1e-12 * rho);
        assert!((p.inv_rho[a] * rho - 1.0).abs() < 1e-12);
        assert!((p.p_over_rho2[a] * rho * rho / want - 1.0).abs() < 1e-12);
    }

    /// With fluid below it only, at a uniform pressure, the body force enters as Adami's
    /// hydrostatic term: g_y = −9.81 m/s² lowers p_a by ρ |g| times the kernel-weighted mean
    /// height of the particle above its fluid neighbours (here dx: only the first row is
    /// within the support); with fluid all round it the term vanishes with the weighted mean
    /// offset; and g_x acts along x as g_y along y (the x part of the sum).
    #[test]
    fn the_body_force_enters_as_a_hydrostatic_term() {
        let p1 = 5.0e3;
        let (m, mut p, grid, a) = lattice(10, |_, _| p1);
        from_fluid(&m, &grid, &mut p, (0.0, 0.0));
        assert!((p.p[a] - p1).abs() < 1e-9 * p1, "{} against {p1}", p.p[a]);
        from_fluid(&m, &grid, &mut p, (0.0, -9.81));
        let drop = p1 - p.p[a];
        let rho = eos::density(p1, RHO0, C * C, 0.0);
        // Only the row below is within the support (h = dx): every r_y is dx, the drop ρ g dx
        // exactly (reached to 1e-13).
        assert!(
            (drop - rho * 9.81 * DX).abs() < 1e-9 * rho * 9.81 * DX,
            "drop {drop} Pa"
        );
        let (m, mut p, grid, a) = lattice(20, |_, _| p1);
        from_fluid(&m, &grid, &mut p, (0.0, -9.81));
        assert!((p.p[a] - p1).abs() < 1e-9 * p1, "{} against {p1}", p.p[a]);
        // Along x alike: fluid on the fiber's −x side only, g in −x; the drop is the same
        // (the lattice is the y case turned by 90°: reached 1.000 × ρ g dx both ways).
        let (m, mut p, grid, a) = lattice_where(|i, _| i < 10, |_, _| p1);
        from_fluid(&m, &grid, &mut p, (-9.81, 0.0));
        let drop_x = p1 - p.p[a];
        assert!(
            (drop_x - drop).abs() < 1e-9 * drop,
            "drop {drop_x} Pa along x, {drop} Pa along y"
        );
    }

    /// A fiber particle without fluid within its support keeps its own state.
    #[test]
    fn without_fluid_near_it_a_fiber_particle_keeps_its_state() {
        let (m, mut p, grid, a) = lattice(5, |_, _| 1.0e3);
        from_fluid(&m, &grid, &mut p, (0.0, 0.0));
        assert!((p.p[a] + 3.0e5).abs() < 1e-6, "{}", p.p[a]);
        assert_eq!(p.rho[a], 0.97 * RHO0);
    }
}
