//! A term of the continuity equation as a unit: what one term adds to dρ/dt of the two
//! particles of a pair, and its rule at a mirror wall.
//!
//! A [`DensityTerm`] is given the pair's mid-step geometry ([`DensityPair`], computed once per
//! pair: the separation moved back by half a step, the relative velocity, the kernel gradient)
//! and the two particles' densities ([`DensitySide`]), and returns one pair value v_ab. How
//! the value is summed is the term's too ([`DensityTerm::WEIGHT`],
//! [`DensityTerm::ANTISYMMETRIC`]): a gains w_b v_ab, b gains ±w_a v_ab, with w the partner's
//! mass (Eq. 9: b gains m_a v_ab) or volume (δ-SPH's diffusion: b gains −V_a v_ab). Its wall
//! rule, [`DensityTerm::image`], says what the mirror image of a fluid particle carries for
//! it (the image's velocity is the no-penetration reflection of every term, in the pair
//! geometry). A scheme (`with_density_scheme!` in [`super::continuity`]) lists its terms as a
//! tuple; the density pass of [`super::rates`] and [`super::batch`] is generic over it
//! ([`DensityTerms`]) and knows no physics.
//!
//! Adding a term: its `DensityTerm` (in its own file, with its unit test), its place in the
//! scheme, its case key and constructor (`case.rs`, `sim.rs`). Up to [`MAX_DENSITY_TERMS`]
//! terms; one more is a change of that constant and a tuple line here.

use crate::kernel::CubicSpline;

/// The largest number of terms in a density scheme (the pass keeps one pair-value buffer per
/// term).
pub const MAX_DENSITY_TERMS: usize = 2;

/// The mid-step geometry of one pair (a, b) for the density pass.
#[derive(Debug, Clone, Copy)]
pub struct DensityPair {
    /// u_a − u_b [m/s] (for an image: the image's velocity in place of u_b).
    pub dux: f64,
    pub duy: f64,
    /// r_a − r_b at the mid-step positions [m]: at the end of the drift moved back by half a
    /// step with the relative velocity.
    pub hx: f64,
    pub hy: f64,
    /// (dW/dr)/r at that distance [1/m⁴]: ∇_a W_ab = f r_ab.
    pub f: f64,
}

impl DensityPair {
    /// The pair at r_a − r_b = (dx, dy) at the end of the drift, relative velocity (dux, duy),
    /// moved back by `half_dt` [s] along it.
    #[inline(always)]
    pub fn new(kernel: &CubicSpline, dux: f64, duy: f64, dx: f64, dy: f64, half_dt: f64) -> Self {
        let (hx, hy) = (dx - half_dt * dux, dy - half_dt * duy);
        // The floor keeps coincident particles (dW/dr = 0 at r = 0) finite.
        let r = (hx * hx + hy * hy).max(1e-300).sqrt();
        DensityPair {
            dux,
            duy,
            hx,
            hy,
            f: kernel.dw_dr(r) / r,
        }
    }
}

/// One particle's fields as a density term reads them (a real particle's, or a mirror
/// image's, made from its fluid particle's by every term's [`DensityTerm::image`]).
#[derive(Debug, Clone, Copy)]
pub struct DensitySide {
    /// ρ [kg/m³].
    pub rho: f64,
}

/// What a density term's pair value is summed with: the partner's mass or its volume.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Weight {
    /// m_b [kg per m of depth] (Eq. 9).
    Mass,
    /// V_b = m_b/ρ_b [m³ per m of depth] (an SPH sum of a field, as δ-SPH's).
    Volume,
}

/// One term of the continuity equation between two particles.
pub trait DensityTerm: Sync {
    /// a gains w_b v_ab with w the partner's [`Weight`].
    const WEIGHT: Weight;
    /// b gains −w_a v_ab if true (a flux: the total of w dρ/dt is unchanged pair by pair),
    /// +w_a v_ab if false.
    const ANTISYMMETRIC: bool;

    /// The pair value v_ab [kg/(m³ s) per unit of the partner's weight]. `fluid_pair`: both
    /// particles are fluid (a pair with a fiber or wall particle in it is not). Zero beyond
    /// the kernel's support is the geometry's (f = 0 there).
    fn value(&self, p: &DensityPair, a: &DensitySide, b: &DensitySide, fluid_pair: bool) -> f64;

    /// The term's rule at a mirror wall: sets in `img` (on entry the fields of fluid particle
    /// b) what b's mirror image carries for this term. The default leaves b's own.
    #[inline(always)]
    fn image(&self, img: &mut DensitySide) {
        let _ = img;
    }
}

/// A density scheme's terms: implemented for tuples of [`DensityTerm`]s.
pub trait DensityTerms: Sync {
    /// The number of terms (≤ [`MAX_DENSITY_TERMS`]).
    const N: usize;

    /// The pair values of the terms, in the scheme's order (the unused entries zero).
    fn values(
        &self,
        p: &DensityPair,
        a: &DensitySide,
        b: &DensitySide,
        fluid_pair: bool,
    ) -> [f64; MAX_DENSITY_TERMS];

    /// The terms' weights and whether each is antisymmetric, in the scheme's order.
    fn weights(&self) -> [(Weight, bool); MAX_DENSITY_TERMS];

    /// The mirror image of fluid particle b (its fields `b`) by every term's rule.
    fn image(&self, b: &DensitySide) -> DensitySide;
}

/// What a partner of weight mass `m` and 1/ρ `inv_rho` multiplies a term's value by, relative
/// to its mass: 1 for [`Weight::Mass`], 1/ρ for [`Weight::Volume`].
#[inline(always)]
pub fn per_mass(w: Weight, inv_rho: f64) -> f64 {
    match w {
        Weight::Mass => 1.0,
        Weight::Volume => inv_rho,
    }
}

/// dρ_a/dt from one partner b: m_b Σ_t per_mass(w_t, 1/ρ_b) v_t, the terms in the scheme's
/// order (so that Eq. 9 with δ-SPH is m_b (c + q/ρ_b)).
#[inline(always)]
pub fn gain_of_a<S: DensityTerms>(
    s: &S,
    v: &[f64; MAX_DENSITY_TERMS],
    mass_b: f64,
    inv_rho_b: f64,
) -> f64 {
    let w = s.weights();
    let mut sum = -0.0;
    for i in 0..S::N {
        // −0 + x = x: a scheme of one term is m_b v exactly.
        sum += per_mass(w[i].0, inv_rho_b) * v[i];
    }
    mass_b * sum
}

/// dρ_b/dt from one partner a of mass `mass_a` and volume `vol_a`: Σ_t ±w_t(a) v_t, the terms
/// in the scheme's order (Eq. 9 with δ-SPH: m_a c − V_a q).
#[inline(always)]
pub fn gain_of_b<S: DensityTerms>(
    s: &S,
    v: &[f64; MAX_DENSITY_TERMS],
    mass_a: f64,
    vol_a: f64,
) -> f64 {
    let w = s.weights();
    let mut sum = -0.0;
    for i in 0..S::N {
        let wa = match w[i].0 {
            Weight::Mass => mass_a,
            Weight::Volume => vol_a,
        };
        if w[i].1 {
            sum -= wa * v[i];
        } else {
            sum += wa * v[i];
        }
    }
    sum
}

macro_rules! density_terms_for_tuple {
    ($n:literal; $($t:ident . $i:tt),+) => {
        impl<$($t: DensityTerm),+> DensityTerms for ($($t,)+) {
            const N: usize = $n;

            #[inline(always)]
            fn values(
                &self,
                p: &DensityPair,
                a: &DensitySide,
                b: &DensitySide,
                fluid_pair: bool,
            ) -> [f64; MAX_DENSITY_TERMS] {
                let mut v = [0.0; MAX_DENSITY_TERMS];
                $(v[$i] = self.$i.value(p, a, b, fluid_pair);)+
                v
            }

            #[inline(always)]
            fn weights(&self) -> [(Weight, bool); MAX_DENSITY_TERMS] {
                let mut w = [(Weight::Mass, false); MAX_DENSITY_TERMS];
                $(w[$i] = ($t::WEIGHT, $t::ANTISYMMETRIC);)+
                w
            }

            #[inline(always)]
            fn image(&self, b: &DensitySide) -> DensitySide {
                let mut img = *b;
                $(self.$i.image(&mut img);)+
                img
            }
        }
    };
}

density_terms_for_tuple!(1; A.0);
density_terms_for_tuple!(2; A.0, B.1);
