//! A term of the momentum equation as a unit: what one term of Eq. (12) or Eq. (13) adds to
//! the force between two particles, and its rule at a mirror wall.
//!
//! A [`PairTerm`] is given the pair's geometry, computed once per pair ([`Pair`]: the
//! distance, the kernel gradient, the masses), and the two [`Side`]s — the fields of a real
//! particle, or of a mirror image of one — and returns the force on the first particle; the
//! second feels the opposite (so momentum is conserved pair by pair). Its wall rule,
//! [`PairTerm::image`], says what the mirror image of a fluid particle carries for this term
//! (the no-slip velocity, the hydrostatic pressure, the Eq. (13) factor). A scheme
//! ([`super::momentum`]) lists its terms as a tuple; the pair loops of [`super::rates`] and
//! [`super::batch`] are generic over it ([`Terms`]) and know no physics. Every call inlines:
//! the loops are compiled once per scheme, with no dispatch per pair.
//!
//! Adding a term: its file under `src/fluid/` (the struct, its `PairTerm`, its unit test), its
//! place in the scheme (`with_scheme!` in [`super::momentum`]), its case key and constructor
//! (`case.rs`, `sim.rs`). A term that reads a per-particle field the [`Side`] does not carry
//! adds it here too; one that needs its own column in the drag split adds a [`Slot`].

use crate::boundary::mirror::MirrorWalls;
use crate::kernel::CubicSpline;

/// The geometry of one pair (a, b), shared by its terms.
#[derive(Debug, Clone, Copy)]
pub struct Pair {
    /// r_a − r_b [m] (the periodic minimum image in x).
    pub dx: f64,
    pub dy: f64,
    /// |r_a − r_b|² [m²].
    pub r2: f64,
    /// |r_a − r_b| [m] and its inverse [1/m].
    pub r: f64,
    pub inv_r: f64,
    /// (dW/dr)/r [1/m⁴]: ∇_a W_ab = f r_ab.
    pub f: f64,
    /// 1/(r² + 0.01h²) [1/m²], the regularised inverse square distance of Eq. (12)'s viscous
    /// term.
    pub inv_reg: f64,
    /// m_a m_b [kg² per m² of depth]: Eq. (12) times m_a has it in front of every sum.
    pub mm: f64,
}

impl Pair {
    /// The pair of `a` and `b` at r_a − r_b = (dx, dy), |r_a − r_b|² = `r2` > 0, with the
    /// kernel `kernel` and the regularisation `eta2` = 0.01h² [m²].
    #[inline(always)]
    pub fn new(
        kernel: &CubicSpline,
        eta2: f64,
        a: &Side,
        b: &Side,
        dx: f64,
        dy: f64,
        r2: f64,
    ) -> Self {
        let r = r2.sqrt();
        // One division for both 1/r and 1/(r² + 0.01h²).
        let reg = r2 + eta2;
        let inv = 1.0 / (r * reg);
        let inv_r = reg * inv;
        Pair {
            dx,
            dy,
            r2,
            r,
            inv_r,
            f: kernel.dw_dr(r) * inv_r,
            inv_reg: r * inv,
            mm: a.mass * b.mass,
        }
    }
}

/// One particle's fields as the terms read them: a real particle's, or a mirror image's
/// (made from its fluid particle's by every term's [`PairTerm::image`]).
#[derive(Debug, Clone, Copy)]
pub struct Side {
    /// m [kg per m of depth].
    pub mass: f64,
    /// 1/ρ [m³/kg].
    pub inv_rho: f64,
    /// P/ρ² [m⁵/(kg s²)].
    pub p_over_rho2: f64,
    /// The velocity in the viscous term of Eq. (12) [m/s].
    pub visc_vx: f64,
    pub visc_vy: f64,
    /// The particle's factor on Eq. (13) (the pair's factor is the product of its two
    /// sides').
    pub cohesion: f64,
}

/// Which part of the split of the fluid force on a fiber a term's share goes to (the
/// `drag_*` columns of `series.csv`, [`super::rates::Drag`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    Pressure = 0,
    Viscous = 1,
    Interparticle = 2,
}

/// The number of [`Slot`]s.
pub const SLOTS: usize = 3;

/// One term of the momentum equation between two particles.
pub trait PairTerm: Sync {
    /// Where its share of the fluid force on a fiber is reported.
    const SLOT: Slot;

    /// The force on a due to b [N per m of depth] (m_a times the term's acceleration of a);
    /// b feels the opposite. Zero beyond the kernel's support is the caller's: a pair is only
    /// asked for inside it.
    fn force(&self, p: &Pair, a: &Side, b: &Side) -> [f64; 2];

    /// The term's rule at a mirror wall: sets in `img` (on entry the fields of fluid particle
    /// b, at distance `d` = wall_y − y_b from the wall) what b's mirror image carries for this
    /// term. The default leaves b's own.
    #[inline(always)]
    fn image(&self, img: &mut Side, d: f64, walls: &MirrorWalls) {
        let _ = (img, d, walls);
    }
}

/// A scheme's terms, summed: implemented for tuples of [`PairTerm`]s.
pub trait Terms: Sync {
    /// The force on a due to b [N per m of depth] by [`Slot`] (zero in a slot no term fills).
    fn forces(&self, p: &Pair, a: &Side, b: &Side) -> [[f64; 2]; SLOTS];

    /// The mirror image of fluid particle b (its fields `b`, at `d` = wall_y − y_b from the
    /// wall) by every term's rule.
    fn image(&self, b: &Side, d: f64, walls: &MirrorWalls) -> Side;
}

/// The sum of the forces by slot and their total, in a fixed order: the slots in order, each
/// one's terms in the scheme's order.
#[inline(always)]
pub fn total(f: &[[f64; 2]; SLOTS]) -> [f64; 2] {
    [f[0][0] + f[1][0] + f[2][0], f[0][1] + f[1][1] + f[2][1]]
}

#[inline(always)]
fn add<T: PairTerm>(t: &T, out: &mut [[f64; 2]; SLOTS], p: &Pair, a: &Side, b: &Side) {
    let [fx, fy] = t.force(p, a, b);
    let s = &mut out[T::SLOT as usize];
    // −0 + x = x for every x: a slot's first term comes out as the term itself.
    s[0] += fx;
    s[1] += fy;
}

macro_rules! terms_for_tuple {
    ($($t:ident . $i:tt),+) => {
        impl<$($t: PairTerm),+> Terms for ($($t,)+) {
            #[inline(always)]
            fn forces(&self, p: &Pair, a: &Side, b: &Side) -> [[f64; 2]; SLOTS] {
                let mut out = [[-0.0; 2]; SLOTS];
                $(add(&self.$i, &mut out, p, a, b);)+
                out
            }

            #[inline(always)]
            fn image(&self, b: &Side, d: f64, walls: &MirrorWalls) -> Side {
                let mut img = *b;
                $(self.$i.image(&mut img, d, walls);)+
                img
            }
        }
    };
}

terms_for_tuple!(A.0);
terms_for_tuple!(A.0, B.1);
terms_for_tuple!(A.0, B.1, C.2);
terms_for_tuple!(A.0, B.1, C.2, D.3);
terms_for_tuple!(A.0, B.1, C.2, D.3, E.4);
