//! Typed errors of the library.

use crate::case::CaseError;

/// Why a guard stopped the run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Breach {
    /// A position, velocity or density is NaN or infinite.
    NonFinite,
    /// ρ/ρ0 outside [guards.density_min, guards.density_max].
    DensityOutOfBand { ratio: f64 },
    /// A fluid particle crossed a wall (y < 0 or y > height).
    CrossedWall { y: f64 },
    /// A particle left the band the neighbor search covers.
    LeftDomain { y: f64 },
    /// A segment of fiber `fiber` (its index in the case) stretched by more than 5 %.
    FiberStretch { stretch: f64, fiber: usize },
}

impl std::fmt::Display for Breach {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Breach::NonFinite => write!(f, "non-finite position, velocity or density"),
            Breach::DensityOutOfBand { ratio } => {
                write!(
                    f,
                    "density ratio rho/rho0 = {ratio:.6} outside the guard band"
                )
            }
            Breach::CrossedWall { y } => write!(f, "fluid particle crossed a wall (y = {y:.6e} m)"),
            Breach::LeftDomain { y } => write!(f, "particle left the domain (y = {y:.6e} m)"),
            Breach::FiberStretch { stretch, fiber } => write!(
                f,
                "a segment of fiber {fiber} stretched by {:.2} % (limit 5 %): raise fiber.{fiber}.ea",
                100.0 * stretch
            ),
        }
    }
}

/// A simulation that stopped because a guard fired.
#[derive(Debug, Clone, PartialEq, thiserror::Error, serde::Serialize)]
#[error("simulation diverged at t = {t:.6e} s, step {step}, particle {particle} (kind {kind}) at ({x:.6e}, {y:.6e}) m: {breach}")]
pub struct Divergence {
    pub t: f64,
    pub step: u64,
    /// Creation index of the particle (stable; the `id` field of the VTK output).
    pub particle: u32,
    pub kind: String,
    pub x: f64,
    pub y: f64,
    pub breach: Breach,
}

/// Errors of a run.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Case(#[from] CaseError),
    #[error(transparent)]
    Diverged(#[from] Divergence),
    #[error("interrupted at t = {t:.6e} s, step {step}; checkpoint {checkpoint} (continue with `fibersph resume`)", checkpoint = checkpoint.display())]
    Interrupted {
        t: f64,
        step: u64,
        checkpoint: std::path::PathBuf,
    },
    #[error(transparent)]
    Checkpoint(#[from] crate::output::checkpoint::CheckpointError),
    #[error("cannot resume: {0}")]
    Resume(String),
    #[error("cannot set up the threads: {0}")]
    Threads(String),
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<std::path::Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().display().to_string(),
            source,
        }
    }
}
