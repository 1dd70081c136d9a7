//! Continuity equation, Eq. (9): dρ_a/dt = Σ_b m_b u_ab · ∇_a W_ab, as a
//! [`DensityTerm`](super::density_term::DensityTerm), and the density scheme that lists the
//! terms of the continuity equation (`with_density_scheme!`).

use super::density_term::{DensityPair, DensitySide, DensityTerm, Weight};

/// Eq. (9)'s term: v_ab = u_ab · ∇_a W_ab at the mid-step geometry; a gains m_b v_ab, b gains
/// m_a v_ab (u_ba · ∇_b W_ba = u_ab · ∇_a W_ab). At a mirror wall the image's velocity is the
/// reflection (u_x, −u_y) of its fluid particle's (no flow through the wall; in the pair
/// geometry), its density its fluid particle's.
#[derive(Debug, Clone, Copy)]
pub struct Continuity;

impl DensityTerm for Continuity {
    const WEIGHT: Weight = Weight::Mass;
    const ANTISYMMETRIC: bool = false;

    #[inline(always)]
    fn value(&self, p: &DensityPair, _: &DensitySide, _: &DensitySide, _: bool) -> f64 {
        density_rate(1.0, p.dux, p.duy, p.hx, p.hy, p.f)
    }
}

/// The contribution of neighbor b to dρ_a/dt [kg/(m³ s)], with `(dx, dy)` = r_a − r_b,
/// `(dux, duy)` = u_a − u_b and `f` = (dW/dr)/r, so that ∇_a W_ab = f·r_ab.
#[inline(always)]
pub fn density_rate(mb: f64, dux: f64, duy: f64, dx: f64, dy: f64, f: f64) -> f64 {
    mb * (dux * dx + duy * dy) * f
}

/// Evaluates `$body` with `$terms` bound to the density scheme of the model `$m` (a
/// [`FluidModel`]): Eq. (9), and δ-SPH's density diffusion ([`super::diffusion`]) where the
/// case has it, in that order (the order of their sums). `$body` is compiled once for each.
///
/// [`FluidModel`]: super::FluidModel
macro_rules! with_density_scheme {
    ($m:expr, |$terms:ident| $body:expr) => {{
        let m: &$crate::fluid::FluidModel = $m;
        if m.diffusion > 0.0 {
            let $terms = &(
                $crate::fluid::continuity::Continuity,
                $crate::fluid::diffusion::Diffusion::new(m.diffusion),
            );
            $body
        } else {
            let $terms = &($crate::fluid::continuity::Continuity,);
            $body
        }
    }};
}
pub(crate) use with_density_scheme;

#[cfg(test)]
mod tests {
    use super::Continuity;
    use crate::boundary::mirror::image_y;
    use crate::fluid::density_term::{DensityPair, DensitySide, DensityTerm, DensityTerms, Weight};
    use crate::fluid::diffusion::{coefficient, Diffusion};
    use crate::fluid::momentum::tests::{lattice, DX, NX};
    use crate::fluid::rates;
    use crate::neighbors::min_image;

    const HALF_DT: f64 = 1e-5;

    /// An example of a new term, written here and nowhere else: a mass-weighted density
    /// relaxation v_ab = γ (ρ_b − ρ_a)(−(dW/dr)/r), a gains m_b v, b gains −m_a v; at a mirror
    /// wall its image carries ρ0 (a wall held at the reference density), not b's.
    #[derive(Clone, Copy)]
    struct Relax {
        gamma: f64,
    }

    impl DensityTerm for Relax {
        const WEIGHT: Weight = Weight::Mass;
        const ANTISYMMETRIC: bool = true;
        fn value(&self, p: &DensityPair, a: &DensitySide, b: &DensitySide, _: bool) -> f64 {
            self.gamma * (b.rho - a.rho) * (-p.f)
        }
        fn image(&self, img: &mut DensitySide) {
            img.rho = 1000.0;
        }
    }

    fn rates_with<S: DensityTerms>(terms: &S) -> Vec<f64> {
        let (m, p, pairs) = lattice();
        let mut out = Vec::new();
        let length = NX as f64 * DX;
        rates::compute_density_rates_with(&m, terms, &pairs, &p, length, HALF_DT, &mut out);
        out
    }

    /// The density scheme of a model with δ-SPH is (Eq. 9, diffusion): the same rates, bit for
    /// bit, whether the pass gets it from the model or from the test; and the diffusion is not
    /// zero on the disturbed lattice.
    #[test]
    fn the_density_scheme_of_a_model_is_its_terms() {
        let (mut m, p, pairs) = lattice();
        let coef = coefficient(0.1, DX, 20.0);
        m.diffusion = coef;
        let mut from_model = Vec::new();
        let length = NX as f64 * DX;
        rates::compute_density_rates(&m, &pairs, &p, length, HALF_DT, &mut from_model);
        assert_eq!(from_model, rates_with(&(Continuity, Diffusion::new(coef))));
        let eq9 = rates_with(&(Continuity,));
        let differs = from_model
            .iter()
            .zip(&eq9)
            .any(|(a, b)| (a - b).abs() > 1.0);
        assert!(differs, "the diffusion adds nothing here");
    }

    /// Eq. (9) through the pass is its sum written out here, Σ_b m_b (u_a − u_b)·∇_a W_ab at
    /// the mid-step geometry over the neighbours and their mirror images (velocity (u_x,
    /// −u_y)): reached 2.7e-16 of the largest, tolerance 1e-12 (the term halved: 0.5). And it is the continuity
    /// equation: a uniform compression u = −α (r − r_c) raises the density at
    /// dρ/dt = −ρ ∇·u = 2αρ, within the lattice's moment error away from the walls and the
    /// periodic seam (reached 3.0 % at worst on this jittered lattice, tolerance 5 %; a sign error is −200 %, a
    /// missing image or a halved term −50 %).
    #[test]
    fn eq9_through_the_pass_is_its_sum_and_minus_rho_div_u() {
        let (m, mut p, pairs) = lattice();
        let walls = m.mirror.unwrap();
        let length = NX as f64 * DX;
        let brute = |p: &crate::particles::Particles| -> Vec<f64> {
            (0..p.len())
                .map(|a| {
                    let mut d = 0.0;
                    let mut add = |dux: f64, duy: f64, dx: f64, dy: f64, mb: f64| {
                        let (hx, hy) = (dx - HALF_DT * dux, dy - HALF_DT * duy);
                        let r = (hx * hx + hy * hy).sqrt();
                        d += mb * (dux * hx + duy * hy) * m.kernel.dw_dr(r) / r;
                    };
                    for b in 0..p.len() {
                        let dx = min_image(p.x[a] - p.x[b], length);
                        if b != a {
                            add(
                                p.vx[a] - p.vx[b],
                                p.vy[a] - p.vy[b],
                                dx,
                                p.y[a] - p.y[b],
                                p.mass[b],
                            );
                        }
                        for wall_y in [0.0, walls.height] {
                            let dy = p.y[a] - image_y(wall_y, p.y[b]);
                            add(p.vx[a] - p.vx[b], p.vy[a] + p.vy[b], dx, dy, p.mass[b]);
                        }
                    }
                    d
                })
                .collect()
        };
        // The pair list stays valid: the velocities change below, not the positions.
        let pass = |p: &crate::particles::Particles| -> Vec<f64> {
            let mut out = Vec::new();
            rates::compute_density_rates_with(
                &m,
                &(Continuity,),
                &pairs,
                p,
                length,
                HALF_DT,
                &mut out,
            );
            out
        };
        let (got, want) = (pass(&p), brute(&p));
        let largest = want.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
        let worst = got
            .iter()
            .zip(&want)
            .fold(0.0_f64, |s, (g, w)| s.max((g - w).abs()));
        assert!(
            largest > 1.0,
            "the lattice's flow is not compressive: {largest}"
        );
        assert!(worst < 1e-12 * largest, "{worst} against {largest}");

        let (alpha, xc, yc) = (2.0, 0.5 * length, 0.5 * walls.height);
        for i in 0..p.len() {
            p.vx[i] = -alpha * (p.x[i] - xc);
            p.vy[i] = -alpha * (p.y[i] - yc);
        }
        let got = pass(&p);
        let mut checked = 0;
        let mut worst: f64 = 0.0;
        for (i, rate) in got.iter().enumerate() {
            let inside = p.x[i] > 3.0 * DX && p.x[i] < length - 3.0 * DX;
            if inside && p.y[i] > 3.0 * DX && p.y[i] < walls.height - 3.0 * DX {
                // The lattice's ρ0 = m/dx², what Σ_b m_b W_ab gives (ρ is set 0.5 % off it).
                let exact = 2.0 * alpha * p.mass[i] / (DX * DX);
                worst = worst.max((rate / exact - 1.0).abs());
                checked += 1;
            }
        }
        assert!(checked >= 30, "{checked} interior particles");
        assert!(worst < 0.05, "Eq. (9) off -rho div u by {worst}");
    }

    /// A density term added to the scheme in a test, without a change to the pass: what it
    /// adds to every particle's dρ/dt is its own sum over the neighbours and their mirror
    /// images with its wall rule (by brute force: reached 2.6e-16 of the largest, tolerance
    /// 1e-12; with b's density on the images instead of the rule's ρ0 it is off by 19 %, the
    /// test asks for more than 1 %), and between particles Σ m_a dρ_a/dt is zero (reached
    /// 2e-16 of the largest m_a dρ/dt).
    #[test]
    fn a_new_density_term_composes_without_changing_the_pass() {
        let (m, p, _) = lattice();
        let relax = Relax { gamma: 0.05 };
        let base = rates_with(&(Continuity,));
        let with = rates_with(&(Continuity, relax));
        let walls = m.mirror.unwrap();
        let length = NX as f64 * DX;
        let side = |i: usize| DensitySide { rho: p.rho[i] };
        let (mut largest, mut worst, mut worst_own_rho, mut total): (f64, f64, f64, f64) =
            (0.0, 0.0, 0.0, 0.0);
        for a in 0..p.len() {
            let (mut d, mut d_own_rho) = (0.0, 0.0);
            for b in 0..p.len() {
                let dx = min_image(p.x[a] - p.x[b], length);
                let (dux, duy) = (p.vx[a] - p.vx[b], p.vy[a] - p.vy[b]);
                let pair = DensityPair::new(&m.kernel, dux, duy, dx, p.y[a] - p.y[b], HALF_DT);
                // Beyond the support at the mid-step distance f = 0: the pass sums every
                // listed pair (within the support and a skin) at that distance.
                if a != b {
                    let v = p.mass[b] * relax.value(&pair, &side(a), &side(b), true);
                    d += v;
                    d_own_rho += v;
                    total += p.mass[a] * v;
                }
                for wall_y in [0.0, walls.height] {
                    let dy = p.y[a] - image_y(wall_y, p.y[b]);
                    let (dux, duy) = (p.vx[a] - p.vx[b], p.vy[a] + p.vy[b]);
                    let pair = DensityPair::new(&m.kernel, dux, duy, dx, dy, HALF_DT);
                    let img = (Continuity, relax).image(&side(b));
                    d += p.mass[b] * relax.value(&pair, &side(a), &img, true);
                    d_own_rho += p.mass[b] * relax.value(&pair, &side(a), &side(b), true);
                }
            }
            let got = with[a] - base[a];
            largest = largest.max(d.abs());
            worst = worst.max((got - d).abs());
            worst_own_rho = worst_own_rho.max((got - d_own_rho).abs());
        }
        assert!(
            largest > 1e2,
            "the example term is not zero here: {largest}"
        );
        assert!(worst < 1e-12 * largest, "{worst} against {largest}");
        assert!(worst_own_rho > 1e-2 * largest, "the wall rule is not seen");
        assert!(total.abs() < 1e-12 * p.mass[0] * largest, "{total}");
    }
}
