//! Checkpoints: every evolving variable of a run, to continue it bit-identically.
//!
//! File layout: the magic `FIBERSPH-CKPT\n`, the format version (u32, little endian), the
//! body length (u64), the body (MessagePack via rmp-serde, named fields), and an FNV-1a 64-bit
//! checksum of the body (u64). It is written to a temporary file, fsync'd, and renamed to
//! `checkpoint/state.ckpt` (replacing it in one step) after the previous one was given the
//! second name `checkpoint/prev.ckpt`, so a run killed at any moment leaves a complete
//! `state.ckpt`; `prev.ckpt` is there for a file damaged after it was written.

use crate::sim::Sample;
/// The simulation's own state, which a checkpoint carries (defined with the simulation).
pub use crate::sim::SimState;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::{Path, PathBuf};

const MAGIC: &[u8; 14] = b"FIBERSPH-CKPT\n";
/// Version of the checkpoint layout; a reader refuses other versions.
pub const FORMAT_VERSION: u32 = 2;

/// The state of the run loop and its writers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunnerState {
    pub next_sample: f64,
    pub next_vtk: f64,
    pub next_checkpoint: f64,
    /// Data rows written to `series.csv`, `profile.csv`, `fiber.csv`.
    pub series_rows: u64,
    pub profile_rows: u64,
    pub fiber_rows: u64,
    /// Snapshots listed in `vtk/fluid.pvd` and `vtk/fiber.pvd`.
    pub fluid_vtk: Vec<(f64, String)>,
    pub fiber_vtk: Vec<(f64, String)>,
    /// The last row of `series.csv` (the momentum residual of the next row needs it).
    pub last_sample: Option<Sample>,
    /// (t, tip deflection) of the first fiber at every sample.
    pub tip_history: Vec<(f64, f64)>,
    pub sampled_at_end: bool,
    pub snapped_at_end: bool,
}

/// A checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    pub fibersph_version: String,
    /// FNV-1a hash of the effective case TOML.
    pub case_hash: u64,
    pub sim: SimState,
    pub run: RunnerState,
}

/// Why a checkpoint could not be used.
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("{0}: {1}")]
    Io(PathBuf, std::io::Error),
    #[error("{0}: not a fibersph checkpoint (bad magic)")]
    Magic(PathBuf),
    #[error(
        "{path}: checkpoint format version {found}, this build reads version {FORMAT_VERSION}"
    )]
    Version { path: PathBuf, found: u32 },
    #[error("{0}: damaged (truncated or checksum mismatch)")]
    Damaged(PathBuf),
    #[error("{0}: cannot decode: {1}")]
    Decode(PathBuf, String),
}

/// FNV-1a 64-bit hash.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The checkpoint folder of a run directory.
pub fn dir_of(run_dir: &Path) -> PathBuf {
    run_dir.join("checkpoint")
}

/// Serialises a checkpoint to bytes.
pub fn encode(c: &Checkpoint) -> Vec<u8> {
    let body = rmp_serde::to_vec_named(c).expect("a checkpoint always serialises");
    let mut out = Vec::with_capacity(body.len() + 40);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(&body);
    out.extend_from_slice(&fnv1a(&body).to_le_bytes());
    out
}

/// Decodes checkpoint bytes read from `path`.
pub fn decode(bytes: &[u8], path: &Path) -> Result<Checkpoint, CheckpointError> {
    let p = || path.to_path_buf();
    if bytes.len() < MAGIC.len() + 12 || &bytes[..MAGIC.len()] != MAGIC {
        return Err(CheckpointError::Magic(p()));
    }
    let mut at = MAGIC.len();
    let version = u32::from_le_bytes(bytes[at..at + 4].try_into().expect("4 bytes"));
    at += 4;
    if version != FORMAT_VERSION {
        return Err(CheckpointError::Version {
            path: p(),
            found: version,
        });
    }
    let len = u64::from_le_bytes(bytes[at..at + 8].try_into().expect("8 bytes")) as usize;
    at += 8;
    if bytes.len() != at + len + 8 {
        return Err(CheckpointError::Damaged(p()));
    }
    let body = &bytes[at..at + len];
    let sum = u64::from_le_bytes(bytes[at + len..].try_into().expect("8 bytes"));
    if sum != fnv1a(body) {
        return Err(CheckpointError::Damaged(p()));
    }
    rmp_serde::from_slice(body).map_err(|e| CheckpointError::Decode(p(), e.to_string()))
}

/// Writes `c` as the newest checkpoint of `run_dir`, keeping the previous one.
pub fn write(run_dir: &Path, c: &Checkpoint) -> Result<PathBuf, CheckpointError> {
    let dir = dir_of(run_dir);
    let io = |e| CheckpointError::Io(dir.clone(), e);
    std::fs::create_dir_all(&dir).map_err(io)?;
    let tmp = dir.join(format!(".state.ckpt.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp).map_err(io)?;
        f.write_all(&encode(c)).map_err(io)?;
        f.sync_all().map_err(io)?;
    }
    let cur = dir.join("state.ckpt");
    if cur.exists() {
        // The current checkpoint becomes `prev.ckpt` by a second name (a hard link, renamed
        // into place), so `state.ckpt` itself is never missing: the rename below replaces it
        // in one step, and a run killed at any moment leaves a complete `state.ckpt`.
        let link = dir.join(format!(".prev.ckpt.tmp{}", std::process::id()));
        let _ = std::fs::remove_file(&link);
        match std::fs::hard_link(&cur, &link) {
            Ok(()) => std::fs::rename(&link, dir.join("prev.ckpt")).map_err(io)?,
            // A file system without hard links: copy instead.
            Err(_) => {
                std::fs::copy(&cur, &link).map_err(io)?;
                std::fs::rename(&link, dir.join("prev.ckpt")).map_err(io)?;
            }
        }
    }
    std::fs::rename(&tmp, &cur).map_err(io)?;
    Ok(cur)
}

/// Reads the checkpoint `name` (`state.ckpt`, `prev.ckpt`) of `run_dir`.
pub fn read_named(run_dir: &Path, name: &str) -> Result<(Checkpoint, PathBuf), CheckpointError> {
    let path = dir_of(run_dir).join(name);
    let bytes = std::fs::read(&path).map_err(|e| CheckpointError::Io(path.clone(), e))?;
    decode(&bytes, &path).map(|c| (c, path))
}

/// Whether `run_dir` has a checkpoint file to resume from (valid or not).
pub fn exists(run_dir: &Path) -> bool {
    let d = dir_of(run_dir);
    d.join("state.ckpt").is_file() || d.join("prev.ckpt").is_file()
}

/// Reads the newest valid checkpoint of `run_dir`: `state.ckpt`, or `prev.ckpt` if that one
/// is missing or damaged (the reason is returned alongside).
pub fn read_latest(
    run_dir: &Path,
) -> Result<(Checkpoint, PathBuf, Option<CheckpointError>), CheckpointError> {
    let read = |name: &str| read_named(run_dir, name);
    match read("state.ckpt") {
        Ok((c, p)) => Ok((c, p, None)),
        Err(e @ CheckpointError::Version { .. }) => Err(e),
        Err(first) => match read("prev.ckpt") {
            Ok((c, p)) => Ok((c, p, Some(first))),
            Err(_) => Err(first),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::case::DtLimit;
    use crate::particles::Particles;

    fn sample() -> Checkpoint {
        let mut p = Particles::default();
        p.push(crate::particles::Kind::Fluid, 0.1, 0.2, 1e-3, 1000.0, 1.0);
        Checkpoint {
            fibersph_version: "x".into(),
            case_hash: 7,
            sim: SimState {
                particles: p,
                t: 0.5,
                step: 3,
                dt: 1e-6,
                dt_limit: DtLimit::Acoustic,
                impulses: Default::default(),
                pair_origin: Default::default(),
                pair_shift: 0.0,
            },
            run: RunnerState {
                next_sample: 0.6,
                next_vtk: 1.0,
                next_checkpoint: 2.0,
                series_rows: 4,
                profile_rows: 0,
                fiber_rows: 0,
                fluid_vtk: vec![(0.0, "fluid_000000.vtp".into())],
                fiber_vtk: vec![],
                last_sample: Some(Sample::default()),
                tip_history: vec![],
                sampled_at_end: true,
                snapped_at_end: false,
            },
        }
    }

    #[test]
    fn round_trip_and_damage() {
        let c = sample();
        let b = encode(&c);
        assert_eq!(decode(&b, Path::new("x")).unwrap(), c);
        let mut bad = b.clone();
        let n = bad.len();
        bad[n / 2] ^= 1;
        assert!(matches!(
            decode(&bad, Path::new("x")),
            Err(CheckpointError::Damaged(_)) | Err(CheckpointError::Decode(..))
        ));
        assert!(matches!(
            decode(&b[..n - 3], Path::new("x")),
            Err(CheckpointError::Damaged(_))
        ));
        let mut v2 = b.clone();
        v2[14] = 3;
        assert!(matches!(
            decode(&v2, Path::new("x")),
            Err(CheckpointError::Version { found: 3, .. })
        ));
    }

    #[test]
    fn falls_back_to_previous() {
        let dir = std::env::temp_dir().join(format!("fibersph-ckpt-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let mut c = sample();
        write(&dir, &c).unwrap();
        c.sim.step = 4;
        write(&dir, &c).unwrap();
        assert_eq!(read_latest(&dir).unwrap().0.sim.step, 4);
        std::fs::write(dir_of(&dir).join("state.ckpt"), b"FIBERSPH-CKPT\ngarbage").unwrap();
        let (c2, path, why) = read_latest(&dir).unwrap();
        assert_eq!(c2.sim.step, 3);
        assert!(path.ends_with("prev.ckpt") && why.is_some());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
