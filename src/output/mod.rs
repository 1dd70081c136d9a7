//! Output files of a run directory (README, "Output directory"): `case.toml`, `run.json`, `series.csv`,
//! `profile.csv`, `vtk/`. Whole files are written to a temporary name, fsync'd and renamed
//! into place, so a killed run leaves only complete files; `series.csv` and `profile.csv` are
//! appended one whole row per write and flushed.

pub mod checkpoint;
pub mod runinfo;
pub mod series;
pub mod vtk;

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same directory, fsync, rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or_else(|| Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Removes the temporary files that a killed run can leave behind in `run_dir`, `vtk/` and
/// `checkpoint/` (named `.NAME.tmpPID` by [`write_atomic`] and the checkpoint writer); the
/// files they were to replace are complete. Returns how many were removed.
pub fn remove_stale_temporaries(run_dir: &Path) -> usize {
    let is_temporary = |name: &str| {
        name.starts_with('.')
            && name
                .rsplit_once(".tmp")
                .is_some_and(|(_, pid)| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
    };
    let mut removed = 0;
    for d in [
        run_dir.to_path_buf(),
        run_dir.join("vtk"),
        run_dir.join("checkpoint"),
    ] {
        let Ok(entries) = std::fs::read_dir(&d) else {
            continue;
        };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if is_temporary(&name) && std::fs::remove_file(e.path()).is_ok() {
                removed += 1;
            }
        }
    }
    removed
}

#[cfg(test)]
mod tests {
    #[test]
    fn stale_temporaries_are_removed_and_nothing_else() {
        let dir = std::env::temp_dir().join(format!("fibersph-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("vtk")).unwrap();
        std::fs::create_dir_all(dir.join("checkpoint")).unwrap();
        let files = [
            ("checkpoint/.state.ckpt.tmp4242", false),
            ("vtk/.fluid_000003.vtp.tmp17", false),
            (".run.json.tmp9", false),
            ("checkpoint/state.ckpt", true),
            ("vtk/.notes.tmp", true),
            ("vtk/.x.tmp12a", true),
            ("series.csv", true),
        ];
        for (f, _) in files {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        assert_eq!(super::remove_stale_temporaries(&dir), 3);
        for (f, kept) in files {
            assert_eq!(dir.join(f).exists(), kept, "{f}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn atomic_write_replaces() {
        let dir = std::env::temp_dir().join(format!("fibersph-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = dir.join("a.txt");
        super::write_atomic(&f, b"one").unwrap();
        super::write_atomic(&f, b"two").unwrap();
        assert_eq!(std::fs::read_to_string(&f).unwrap(), "two");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
