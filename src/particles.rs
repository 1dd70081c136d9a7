//! Structure-of-arrays particle storage for fluid and wall particles (fiber particles join in a
//! later kind).
//!
//! All particles of all kinds live in one set of arrays, kept sorted by neighbor-search cell
//! (see [`crate::neighbors`]). The original creation index of each particle is kept in `id`,
//! so outputs and diagnostics can be written in a stable order whatever the current sort.

/// What a particle is. Fluid particles move; wall particles are fixed.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
#[repr(u8)]
pub enum Kind {
    /// A weakly compressible fluid particle (Eqs. 9, 11, 12).
    #[default]
    Fluid = 0,
    /// A fixed wall particle (Adami et al. 2012 boundary, see [`crate::boundary::walls`]).
    Wall = 1,
    /// A particle of an EBG fiber (Eq. 14), moved by tension, bending and external forces.
    Fiber = 2,
}

/// Particle state, one entry per particle in each array.
///
/// Units: positions [m], velocities [m/s], density [kg/m³], pressure [Pa], mass [kg per m of
/// depth], accelerations [m/s²], density rate [kg/(m³ s)].
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Particles {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Velocity. Wall particles hold the wall velocity (zero for fixed walls).
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    /// Velocity that the viscous term (Eq. 12) sees for this particle with wall particles
    /// (`walls.model = "particles"`): the velocity itself for fluid particles, the Adami ghost
    /// velocity 2u_w − ũ_w for wall particles. Unused (zero) with mirror walls, where the
    /// viscous term reads the velocity itself.
    pub visc_vx: Vec<f64>,
    pub visc_vy: Vec<f64>,
    pub rho: Vec<f64>,
    pub p: Vec<f64>,
    pub mass: Vec<f64>,
    /// Factor on the interparticle force Eq. (13) for pairs with this particle as partner:
    /// 1 for fluid, 1 or 0 for walls (case key `cohesion.with_walls`) and for fibers
    /// (`cohesion.with_fibers`).
    pub cohesion: Vec<f64>,
    /// Rates from the last force evaluation (fluid only; zero for walls).
    pub ax: Vec<f64>,
    pub ay: Vec<f64>,
    /// Derived from p and ρ after every density update (not carried through the sort):
    /// P/ρ² [m⁵/(kg s²)] and 1/ρ [m³/kg], so that the pair loop has no per-pair division by ρ.
    pub p_over_rho2: Vec<f64>,
    pub inv_rho: Vec<f64>,
    pub kind: Vec<Kind>,
    /// Creation index, stable under reordering.
    pub id: Vec<u32>,
}

impl Particles {
    /// The first way in which `other` is a different set of particles from `self`, as
    /// created: count, kind, creation index, initial position, mass or Eq. (13) factor (the
    /// fields a case fixes when it builds the particles; velocity, density and pressure are
    /// state and are not compared). None when both are the same set in the same order.
    pub fn layout_difference(&self, other: &Particles) -> Option<String> {
        if self.len() != other.len() {
            return Some(format!("{} particles, not {}", other.len(), self.len()));
        }
        (0..self.len()).find_map(|i| {
            let what = if self.kind[i] != other.kind[i] {
                "kind"
            } else if self.id[i] != other.id[i] {
                "creation index"
            } else if self.x[i] != other.x[i] || self.y[i] != other.y[i] {
                "initial position"
            } else if self.mass[i] != other.mass[i] {
                "mass"
            } else if self.cohesion[i] != other.cohesion[i] {
                "Eq. (13) factor"
            } else {
                return None;
            };
            Some(format!("particle {} has another {what}", self.id[i]))
        })
    }

    /// Number of particles of all kinds.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Appends one particle at rest with density `rho`.
    pub fn push(&mut self, kind: Kind, x: f64, y: f64, mass: f64, rho: f64, cohesion: f64) {
        let id = self.x.len() as u32;
        self.x.push(x);
        self.y.push(y);
        self.vx.push(0.0);
        self.vy.push(0.0);
        self.visc_vx.push(0.0);
        self.visc_vy.push(0.0);
        self.rho.push(rho);
        self.p.push(0.0);
        self.mass.push(mass);
        self.cohesion.push(cohesion);
        self.ax.push(0.0);
        self.ay.push(0.0);
        self.p_over_rho2.push(0.0);
        self.inv_rho.push(1.0 / rho);
        self.kind.push(kind);
        self.id.push(id);
    }

    /// Recomputes `p_over_rho2` and `inv_rho` of particle i from its p and ρ.
    #[inline(always)]
    pub fn refresh_derived(&mut self, i: usize) {
        let inv = 1.0 / self.rho[i];
        self.inv_rho[i] = inv;
        self.p_over_rho2[i] = self.p[i] * inv * inv;
    }

    /// Number of particles of one kind.
    pub fn count(&self, kind: Kind) -> usize {
        self.kind.iter().filter(|&&k| k == kind).count()
    }

    /// Applies the permutation `perm` (new index i takes old index perm[i]) to the state
    /// arrays. The derived arrays (`p`, `p_over_rho2`, `inv_rho`, `visc_vx`,
    /// `visc_vy`) are not carried: a step recomputes them after the sort, before any use.
    ///
    /// Between two steps few particles change cell, so only the entries that move are
    /// copied, unless more than an eighth do. `scratch` holds the buffers, so no allocation
    /// happens once they have grown.
    pub fn permute(&mut self, perm: &[u32], scratch: &mut PermuteScratch) {
        let n = self.len();
        debug_assert_eq!(perm.len(), n);
        scratch.moved.clear();
        scratch
            .moved
            .extend((0..n as u32).filter(|&i| perm[i as usize] != i));
        if scratch.moved.is_empty() {
            return;
        }
        let sparse = scratch.moved.len() <= n / 8;
        let moved = &scratch.moved;
        for arr in [
            &mut self.x,
            &mut self.y,
            &mut self.vx,
            &mut self.vy,
            &mut self.rho,
            &mut self.mass,
            &mut self.cohesion,
            &mut self.ax,
            &mut self.ay,
        ] {
            apply(arr, perm, moved, sparse, &mut scratch.f);
        }
        apply(&mut self.id, perm, moved, sparse, &mut scratch.u);
        apply(&mut self.kind, perm, moved, sparse, &mut scratch.k);
        for arr in [
            &mut self.p,
            &mut self.p_over_rho2,
            &mut self.inv_rho,
            &mut self.visc_vx,
            &mut self.visc_vy,
        ] {
            arr.resize(n, 0.0);
        }
    }
}

/// `arr[i] = old arr[perm[i]]` for every i, touching only the indices in `moved` when
/// `sparse` (the others have perm[i] = i).
fn apply<T: Copy + Send + Sync + Default>(
    arr: &mut Vec<T>,
    perm: &[u32],
    moved: &[u32],
    sparse: bool,
    buf: &mut Vec<T>,
) {
    use rayon::prelude::*;
    buf.clear();
    if sparse {
        buf.extend(moved.iter().map(|&i| arr[perm[i as usize] as usize]));
        for (&i, &v) in moved.iter().zip(buf.iter()) {
            arr[i as usize] = v;
        }
    } else {
        buf.resize(arr.len(), T::default());
        buf.par_iter_mut()
            .zip(perm.par_iter())
            .with_min_len(4096)
            .for_each(|(o, &src)| *o = arr[src as usize]);
        std::mem::swap(arr, buf);
    }
}

/// Reusable buffers for [`Particles::permute`].
#[derive(Debug, Default, Clone)]
pub struct PermuteScratch {
    moved: Vec<u32>,
    f: Vec<f64>,
    u: Vec<u32>,
    k: Vec<Kind>,
}
