//! fibersph: SPH–EBG simulation of flexible fibers in viscous channel flow, after Yang, Liu &
//! Peng, Phys. Rev. E 90, 063011 (2014).
//!
//! Where the equations live:
//!
//! | equation | module |
//! |---|---|
//! | Eq. (2) body-force ramp | [`boundary::body_force`] |
//! | Eq. (5) cubic-spline kernel | [`kernel`] |
//! | Eq. (9) continuity | [`fluid::continuity`] |
//! | Eq. (11) equation of state | [`fluid::eos`] |
//! | Eq. (12), the scheme of its terms | [`fluid::momentum`] |
//! | Eq. (12) pressure term | [`fluid::pressure`] |
//! | Eq. (12) viscous term (Morris) | [`fluid::viscosity`] |
//! | Eq. (13) interparticle force | [`fluid::cohesion`] |
//! | a pair term as a unit (force, wall rule) | [`fluid::term`] |
//! | δ-SPH density diffusion (option) | [`fluid::diffusion`] |
//! | particle shifting (option) | [`fluid::shifting`] |
//! | Eqs. (14)–(18) fibers (EBG) | [`fiber`] |
//! | a fiber particle's pressure in Eq. (12): its own (Eq. 9) or the fluid's (option) | [`fiber::pressure`] |
//! | Eqs. (23)–(25) porous layer | [`boundary::porous`] |
//! | walls (mirror images; Adami et al. 2012) | [`boundary::walls`] |
//! | periodic x | [`boundary::periodic`], [`neighbors`] |
//! | the pair loops over the half pair list | [`fluid::rates`], [`neighbors::pairs`] |
//! | time stepping, dt criteria | [`integrate`], [`sim`] |
//! | Eqs. (26)–(28) drag smoothing, fits, conversion; modes; figures | [`analysis`] |
//! | the paper's study (`fibersph paper`) | [`paper`] |
//! | studies of several runs: keep, resume, side by side | [`study`] |
//! | parameter sweeps (`fibersph sweep`), their Slurm job array | [`sweep`] |
//! | the exact start-up channel flow (`fibersph validate channel`) | [`validate::channel`] |
//! | the added mass of a plate across the channel (`fibersph validate added-mass`) | [`validate::added_mass`] |
//!
//! The library never prints: it logs through `tracing` and reports progress through a
//! callback; the binary sets up logging and the progress bar.

pub mod analysis;
pub mod bench;
pub mod boundary;
pub mod case;
pub mod error;
pub mod fiber;
pub mod fluid;
pub mod integrate;
pub mod kernel;
pub mod neighbors;
pub mod output;
pub mod paper;
pub mod particles;
pub mod pool;
pub mod run;
pub mod sim;
pub mod study;
pub mod sweep;
pub mod validate;

pub use error::{Divergence, Error};

/// The crate version.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
