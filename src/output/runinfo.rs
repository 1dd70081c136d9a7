//! `run.json`: what ran, how, and how it ended.

use super::write_atomic;
use crate::error::Divergence;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::{SystemTime, UNIX_EPOCH};

/// How a run stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Running,
    Finished,
    Interrupted,
    Diverged,
}

/// The content of `run.json`.
#[derive(Debug, Clone, Serialize)]
pub struct RunInfo {
    pub fibersph_version: String,
    /// Git commit of the build, if known.
    pub git_hash: Option<String>,
    pub case: String,
    pub threads: usize,
    /// The instruction set of the pair loops ("baseline", "avx2", "avx512"; the results do not
    /// depend on it).
    pub isa: String,
    /// Start time, UTC, ISO 8601.
    pub started: String,
    pub ended: Option<String>,
    pub status: Status,
    pub steps: u64,
    /// Simulated time reached [s].
    pub t: f64,
    pub t_end: f64,
    pub n_fluid: usize,
    pub n_wall: usize,
    /// Wall-clock time of the time loop [s] (of this process: since the resume for a resumed
    /// run; `segments` holds each part's).
    pub wall_s: f64,
    /// Particle (fluid and fiber) updates per second of wall-clock time.
    pub particle_updates_per_s: f64,
    /// Wall-clock time per phase of the steps [s] (of this process: since the resume for a
    /// resumed run).
    pub phase_s: crate::sim::PhaseTimes,
    /// How often the pair list was built (sort by cell + listing; the other steps reuse it).
    pub pair_list_builds: u64,
    /// Peak resident memory of the process [bytes] (Linux; absent elsewhere).
    pub peak_memory_bytes: Option<u64>,
    /// The guard that stopped a diverged run.
    pub divergence: Option<Divergence>,
    /// The case keys changed when the run was resumed (`fibersph resume --set`), oldest
    /// first, each with the time it was continued from: the rows of `series.csv` before that
    /// time ran with the keys before the change.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub changes: Vec<Change>,
    /// The pieces of the run, oldest first: the start and every resume, each with the build
    /// that ran it from there (a run resumed by another build mixes two builds' results).
    pub segments: Vec<Segment>,
}

/// One piece of a run: from its start or a resume on, by one build.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Simulated time [s] and step it started from (0 for the run's start).
    pub t: f64,
    pub step: u64,
    /// The build's git commit (with "-dirty" for uncommitted changes), if known.
    pub git_hash: Option<String>,
    /// When it started, UTC, ISO 8601.
    pub started: String,
    /// Wall-clock time of its time loop [s] (so far, while it runs; absent in the files of
    /// older builds).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_s: Option<f64>,
}

impl Segment {
    /// The segment that `info`'s process runs, from time `t` [s] and `step` on.
    pub fn of(info: &RunInfo, t: f64, step: u64) -> Self {
        Self {
            t,
            step,
            git_hash: info.git_hash.clone(),
            started: info.started.clone(),
            wall_s: None,
        }
    }
}

/// The segments recorded in `dir/run.json` (an older or damaged file: none).
pub fn recorded_segments(dir: &Path) -> Vec<Segment> {
    recorded(dir, "segments")
}

/// The list `key` of `dir/run.json` (none if the file, the key or its form is not there).
fn recorded<T: serde::de::DeserializeOwned>(dir: &Path, key: &str) -> Vec<T> {
    std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| serde_json::from_value(v.get(key)?.clone()).ok())
        .unwrap_or_default()
}

/// A change of a run's case when it was resumed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Change {
    /// Simulated time [s] and step of the checkpoint the run was continued from.
    pub t: f64,
    pub step: u64,
    /// The keys set, `KEY=VALUE`.
    pub set: Vec<String>,
    /// The run directory it was branched from (`resume --out`), if not its own.
    pub from: Option<String>,
}

/// The changes recorded in `dir/run.json`, if it holds any (an older or damaged file: none).
pub fn recorded_changes(dir: &Path) -> Vec<Change> {
    recorded(dir, "changes")
}

impl RunInfo {
    /// Writes `run.json` in `dir` atomically.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).expect("serialisable");
        write_atomic(&dir.join("run.json"), text.as_bytes())
    }
}

/// The peak resident set size of this process [bytes] (`VmHWM` of /proc/self/status; None
/// where that is not available).
pub fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The git commit the binary was built from, if the build could tell.
pub fn git_hash() -> Option<String> {
    option_env!("FIBERSPH_GIT_HASH")
        .filter(|s| !s.is_empty())
        .map(str::to_string)
}

/// Now, UTC, as `YYYY-MM-DDTHH:MM:SSZ`.
pub fn now_utc() -> String {
    let secs = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0);
    utc_string(secs)
}

/// Seconds since the Unix epoch as `YYYY-MM-DDTHH:MM:SSZ` (proleptic Gregorian calendar).
pub fn utc_string(secs: i64) -> String {
    let days = secs.div_euclid(86_400);
    let sod = secs.rem_euclid(86_400);
    // Civil-from-days (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        sod / 3600,
        sod % 3600 / 60,
        sod % 60
    )
}

#[cfg(test)]
mod tests {
    #[test]
    fn utc_format() {
        assert_eq!(super::utc_string(0), "1970-01-01T00:00:00Z");
        assert_eq!(super::utc_string(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(super::utc_string(1_797_000_000), "2026-12-11T14:40:00Z");
    }
}
