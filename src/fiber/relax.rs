//! Static equilibrium of a chain by damped dynamic relaxation: velocity Verlet on
//! m du/dt = F_internal + F_external − m γ u, with some particles held. For validation
//! against beam theory (the cantilever and uniform-load cases of docs/method.md §3(d)).

use super::{chain_forces, stable_dt, Elasticity};

/// A relaxation problem: a chain with per-particle mass, held particles and external loads.
#[derive(Debug, Clone)]
pub struct Relaxation {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Particle mass [kg per m].
    pub mass: f64,
    /// Held particles keep their position.
    pub held: Vec<bool>,
    /// External force on each particle [N per m].
    pub load: Vec<[f64; 2]>,
    pub elasticity: Elasticity,
}

/// How a relaxation ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relaxed {
    pub steps: usize,
    /// Largest net force on a free particle at the end, over the largest load [-].
    pub residual: f64,
}

impl Relaxation {
    /// Relaxes to equilibrium: stops when the largest net force on a free particle is below
    /// `tol` times the largest load, or after `max_steps`. The damping rate is set to
    /// `omega1` [1/s], the estimated lowest angular frequency (critical damping of that mode).
    pub fn run(&mut self, omega1: f64, tol: f64, max_steps: usize) -> Relaxed {
        let n = self.x.len();
        let (dt_t, dt_b) = stable_dt(&self.elasticity, self.mass);
        let dt = 0.5 * dt_t.min(dt_b);
        let gamma = 2.0 * omega1;
        let load_scale = self
            .load
            .iter()
            .map(|l| l[0].hypot(l[1]))
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let (mut vx, mut vy) = (vec![0.0; n], vec![0.0; n]);
        let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
        let net = |this: &Self, fx: &mut [f64], fy: &mut [f64]| {
            chain_forces(&this.x, &this.y, &this.elasticity, fx, fy);
            let mut worst: f64 = 0.0;
            for k in 0..n {
                fx[k] += this.load[k][0];
                fy[k] += this.load[k][1];
                if !this.held[k] {
                    worst = worst.max(fx[k].hypot(fy[k]));
                }
            }
            worst
        };
        let mut residual = net(self, &mut fx, &mut fy) / load_scale;
        let decay = (-gamma * dt).exp();
        for step in 0..max_steps {
            if residual < tol && step > 0 {
                return Relaxed {
                    steps: step,
                    residual,
                };
            }
            for k in 0..n {
                if self.held[k] {
                    continue;
                }
                vx[k] = vx[k] * decay + dt * fx[k] / self.mass;
                vy[k] = vy[k] * decay + dt * fy[k] / self.mass;
                self.x[k] += dt * vx[k];
                self.y[k] += dt * vy[k];
            }
            residual = net(self, &mut fx, &mut fy) / load_scale;
        }
        Relaxed {
            steps: max_steps,
            residual,
        }
    }
}
