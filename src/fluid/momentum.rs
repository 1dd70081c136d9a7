//! Momentum equation, Eq. (12), with the interparticle force of Eq. (13): the scheme that
//! lists its terms.
//!
//! du_a/dt = g − Σ_b m_b (P_a/ρ_a² + P_b/ρ_b²) ∇_a W_ab
//!             + Σ_b m_b (μ_a+μ_b) (r_ab·∇_a W_ab) / (ρ_a ρ_b (r_ab² + 0.01h²)) u_ab + Σ_b F^I_ab/m_a
//!
//! Each sum is a [`PairTerm`](super::term::PairTerm) in its own module — the pressure term
//! ([`super::pressure`]), Morris' viscous term ([`super::viscosity`]), Eq. (13)
//! ([`super::cohesion`]) — with its rule at a mirror wall. `with_scheme!` hands the terms of
//! a [`FluidModel`](super::FluidModel) to the pair loops as one tuple, so that the loops are
//! compiled once per combination of terms (the body force g is added by the loops' start
//! value).

/// Evaluates `$body` with `$terms` bound to the terms of the model `$m` (a [`FluidModel`]):
/// the pressure and viscous terms of Eq. (12), and Eq. (13) where the case has it, in that
/// order (the order of their sums). `$body` is compiled once for each combination.
///
/// [`FluidModel`]: super::FluidModel
macro_rules! with_scheme {
    ($m:expr, |$terms:ident| $body:expr) => {{
        let m: &$crate::fluid::FluidModel = $m;
        let viscous = $crate::fluid::viscosity::Viscous::new(m.mu);
        match &m.cohesion {
            Some(c) => {
                let $terms = &($crate::fluid::pressure::Pressure, viscous, c.clone());
                $body
            }
            None => {
                let $terms = &($crate::fluid::pressure::Pressure, viscous);
                $body
            }
        }
    }};
}
pub(crate) use with_scheme;

#[cfg(test)]
pub(crate) mod tests {
    use crate::boundary::mirror::{image_y, MirrorWalls};
    use crate::fluid::pressure::Pressure;
    use crate::fluid::rates::{self, Rate};
    use crate::fluid::term::{Pair, PairTerm, Side, Slot, Terms};
    use crate::fluid::viscosity::Viscous;
    use crate::fluid::FluidModel;
    use crate::neighbors::pairs::PairBands;
    use crate::neighbors::{min_image, CellGrid};
    use crate::particles::{Kind, Particles, PermuteScratch};

    /// An example of a new term, written here and nowhere else: a pair damping
    /// F_a = γ m_a m_b (dW/dr / r) (u_a − u_b) (dW/dr < 0: it opposes the relative velocity).
    /// It reads the viscous velocity, so at a mirror wall its image is the viscous term's
    /// (listed after it, it sees that rule's −v); its own rule adds nothing. `INTERPARTICLE`
    /// reports it in the slot of Eq. (13) instead of the viscous one.
    #[derive(Clone, Copy)]
    struct Damping<const INTERPARTICLE: bool> {
        gamma: f64,
    }

    impl<const INTERPARTICLE: bool> PairTerm for Damping<INTERPARTICLE> {
        const SLOT: Slot = if INTERPARTICLE {
            Slot::Interparticle
        } else {
            Slot::Viscous
        };
        fn force(&self, p: &Pair, a: &Side, b: &Side) -> [f64; 2] {
            let c = self.gamma * p.mm * p.f;
            [c * (a.visc_vx - b.visc_vx), c * (a.visc_vy - b.visc_vy)]
        }
    }

    pub(crate) const DX: f64 = 1e-3;
    pub(crate) const NX: usize = 16;
    pub(crate) const NY: usize = 10;

    /// A lattice of NX × NY fluid particles between mirror walls, its densities, pressures and
    /// velocities disturbed deterministically, with its pair list.
    pub(crate) fn lattice() -> (FluidModel, Particles, PairBands) {
        let (rho0, c, mu) = (1000.0, 20.0, 1e-3);
        let mut m = FluidModel::new(DX, rho0, c, mu, None);
        let walls = MirrorWalls {
            height: NY as f64 * DX,
            g_y: -9.81,
            cohesion: 1.0,
            curvature: 0.0,
        };
        m.mirror = Some(walls);
        let mut p = Particles::default();
        for i in 0..NX {
            for j in 0..NY {
                let s = ((7 * i + 13 * j) % 11) as f64 / 11.0 - 0.5;
                let (x, y) = ((i as f64 + 0.5 + 0.1 * s) * DX, (j as f64 + 0.5) * DX);
                p.push(
                    Kind::Fluid,
                    x,
                    y,
                    rho0 * DX * DX,
                    rho0 * (1.0 + 0.01 * s),
                    1.0,
                );
            }
        }
        for i in 0..p.len() {
            let s = ((5 * i) % 9) as f64 / 9.0 - 0.5;
            p.vx[i] = 0.3 + 0.2 * s;
            p.vy[i] = 0.1 * s * s;
            p.p[i] = c * c * (p.rho[i] - rho0);
        }
        let mut pairs = PairBands::new(m.kernel.support(), 0.2 * DX);
        let length = NX as f64 * DX;
        // The grid reaches beyond the walls, where the images of the particles near them lie.
        let band = 3.0 * DX;
        let mut grid = CellGrid::new(length, -band, NY as f64 * DX + band, pairs.cutoff(), 1);
        let perm = grid.sort(&p.x, &p.y).unwrap().to_vec();
        p.permute(&perm, &mut PermuteScratch::default());
        for i in 0..p.len() {
            p.refresh_derived(i);
        }
        pairs.build(&grid, &p, &p.x, &p.y, Some(walls));
        m.set_particles(&p);
        (m, p, pairs)
    }

    fn rates_with<S: Terms>(
        m: &FluidModel,
        terms: &S,
        p: &Particles,
        pairs: &PairBands,
    ) -> Vec<Rate> {
        let mut out = Vec::new();
        let g = (0.5, -9.81);
        rates::compute_rates_with(
            m,
            terms,
            pairs,
            p,
            NX as f64 * DX,
            g,
            &mut out,
            &mut Vec::new(),
        );
        out
    }

    /// The scheme of a model without Eq. (13) is (pressure, viscous): the same rates, bit for
    /// bit, whether the loops get it from the model or from the test.
    #[test]
    fn the_scheme_of_a_model_is_its_terms() {
        let (m, p, pairs) = lattice();
        let mut out = Vec::new();
        rates::compute_rates(
            &m,
            &pairs,
            &p,
            NX as f64 * DX,
            (0.5, -9.81),
            &mut out,
            &mut Vec::new(),
        );
        let direct = rates_with(&m, &(Pressure, Viscous::new(m.mu)), &p, &pairs);
        assert_eq!(out, direct);
        // And a term left out matters (the viscous term is not zero on this lattice).
        let pressure_only = rates_with(&m, &(Pressure,), &p, &pairs);
        assert!(out
            .iter()
            .zip(&pressure_only)
            .any(|(a, b)| (a.ax - b.ax).abs() > 1e-6));
    }

    /// A term added to the scheme in a test, without a change to the pair loops: what it adds
    /// to every particle's acceleration is its own sum over the particle's neighbours and
    /// their mirror images (computed here by brute force: reached 3.5e-16 of the largest,
    /// tolerance 1e-12; without the images it is off by 40 % near the walls), and between
    /// particles it conserves momentum (reached 5e-16 of m_a times the largest). The same in
    /// the viscous slot and in Eq. (13)'s: the total counts each slot's both components (a
    /// slot's x part subtracted instead of added fails it).
    #[test]
    fn a_new_term_composes_without_changing_the_loops() {
        composes(Damping::<false> { gamma: 2e-3 });
        composes(Damping::<true> { gamma: 2e-3 });
    }

    fn composes<T: PairTerm + Copy>(damping: T) {
        let (m, p, pairs) = lattice();
        let visc = Viscous::new(m.mu);
        let base = rates_with(&m, &(Pressure, visc), &p, &pairs);
        let with = rates_with(&m, &(Pressure, visc, damping), &p, &pairs);
        let walls = m.mirror.unwrap();
        let length = NX as f64 * DX;
        let support = m.kernel.support();
        let side = |i: usize| Side {
            mass: p.mass[i],
            inv_rho: p.inv_rho[i],
            p_over_rho2: p.p_over_rho2[i],
            visc_vx: p.vx[i],
            visc_vy: p.vy[i],
            cohesion: 1.0,
        };
        let mut largest: f64 = 0.0;
        let mut worst: f64 = 0.0;
        let mut momentum = [0.0; 2];
        for a in 0..p.len() {
            let mut f = [0.0; 2];
            let mut add = |bs: &Side, dx: f64, dy: f64, real: bool| {
                let r2 = dx * dx + dy * dy;
                if r2 < support * support && r2 > 0.0 {
                    let pair = Pair::new(&m.kernel, m.eta2, &side(a), bs, dx, dy, r2);
                    let t = damping.force(&pair, &side(a), bs);
                    f[0] += t[0];
                    f[1] += t[1];
                    if real {
                        momentum[0] += t[0];
                        momentum[1] += t[1];
                    }
                }
            };
            for b in 0..p.len() {
                let dx = min_image(p.x[a] - p.x[b], length);
                add(&side(b), dx, p.y[a] - p.y[b], true);
                for wall_y in [0.0, walls.height] {
                    let img = (Pressure, visc, damping).image(&side(b), wall_y - p.y[b], &walls);
                    add(&img, dx, p.y[a] - image_y(wall_y, p.y[b]), false);
                }
            }
            let inv_m = 1.0 / p.mass[a];
            let got = [with[a].ax - base[a].ax, with[a].ay - base[a].ay];
            for k in 0..2 {
                largest = largest.max((f[k] * inv_m).abs());
                worst = worst.max((got[k] - f[k] * inv_m).abs());
            }
        }
        assert!(
            largest > 1e-3,
            "the example term is not zero here: {largest}"
        );
        assert!(worst < 1e-12 * largest, "{worst} against {largest}");
        let scale = p.mass[0] * largest;
        assert!(momentum[0].abs() < 1e-12 * scale && momentum[1].abs() < 1e-12 * scale);
    }
}
