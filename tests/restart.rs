//! Long runs that survive: checkpoint, interrupt, resume — bit-identical to a straight run.

mod common;

use fibersph::case::Case;
use fibersph::run::{self, RunConfig};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use common::builtin;

fn tmpdir(tag: &str) -> PathBuf {
    common::tmpdir("restart", tag)
}

fn read(dir: &Path, f: &str) -> Vec<u8> {
    std::fs::read(dir.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"))
}

/// Runs `case` straight through, and again interrupted after `stop_at` steps and resumed;
/// the final checkpoints, `series.csv` and the other outputs must be byte-identical.
fn straight_vs_resumed(case: &Case, stop_at: u64, tag: &str, files: &[&str]) {
    let a = tmpdir(&format!("{tag}-a"));
    run::run(case, &RunConfig::new(a.clone(), 1), &mut |_| {}).unwrap();

    let b = tmpdir(&format!("{tag}-b"));
    let flag = Arc::new(AtomicBool::new(false));
    let mut cfg = RunConfig::new(b.clone(), 1);
    cfg.interrupt = Some(flag.clone());
    let err = run::run(case, &cfg, &mut |p| {
        if p.step == stop_at {
            flag.store(true, Ordering::SeqCst);
        }
    })
    .unwrap_err();
    match err {
        fibersph::Error::Interrupted { step, .. } => assert_eq!(step, stop_at),
        e => panic!("expected an interruption, got {e}"),
    }
    let info: serde_json::Value = serde_json::from_slice(&read(&b, "run.json")).unwrap();
    assert_eq!(info["status"], "interrupted");
    // Resume on two threads: results do not depend on the thread count either.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| run::resume(&RunConfig::new(b.clone(), 2), &mut |_| {}).unwrap());
    let info: serde_json::Value = serde_json::from_slice(&read(&b, "run.json")).unwrap();
    assert_eq!(info["status"], "finished");
    // Two segments, the start and the resume at the interrupted step, each with its build.
    let segments = info["segments"].as_array().unwrap();
    assert_eq!(segments.len(), 2, "{segments:?}");
    assert_eq!(
        (segments[0]["t"].as_f64(), segments[0]["step"].as_u64()),
        (Some(0.0), Some(0))
    );
    assert_eq!(segments[1]["step"].as_u64(), Some(stop_at));
    assert!(segments[1]["t"].as_f64().unwrap() > 0.0);
    assert_eq!(segments[1]["git_hash"], info["git_hash"]);

    assert!(
        read(&a, "checkpoint/state.ckpt") == read(&b, "checkpoint/state.ckpt"),
        "final checkpoints differ"
    );
    for f in files {
        assert!(
            read(&a, f) == read(&b, f),
            "{f} differs between straight and resumed runs"
        );
    }
    std::fs::remove_dir_all(&a).unwrap();
    std::fs::remove_dir_all(&b).unwrap();
}

#[test]
fn channel_restart_is_bit_identical() {
    let case = small_channel(&[
        "time.t_end=0.01",
        "output.sample_every=5e-4",
        "output.vtk_every=4e-3",
        "output.checkpoint_every=3e-3",
    ]);
    straight_vs_resumed(
        &case,
        1003,
        "channel",
        &["series.csv", "vtk/fluid.pvd", "vtk/fluid_000002.vtp"],
    );
}

#[test]
fn fiber_restart_is_bit_identical() {
    let case = builtin("vibration", &["time.t_end=0.02", "output.vtk_every=5e-3"]);
    straight_vs_resumed(
        &case,
        2111,
        "fiber",
        &["series.csv", "fiber.csv", "vtk/fiber.pvd", "summary.json"],
    );
}

/// With fiber sub-steps in a fluid too: between steps the particles hold the whole
/// acceleration and the sub-steps recompute the elastic part from the positions, so the
/// checkpoint needs nothing more.
#[test]
fn substepped_fiber_restart_is_bit_identical() {
    let case = builtin(
        "demo",
        &[
            "time.t_end=0.004",
            "time.fiber_substeps=3",
            "output.vtk_every=2e-3",
        ],
    );
    straight_vs_resumed(
        &case,
        421,
        "substeps",
        &[
            "series.csv",
            "fiber.csv",
            "vtk/fiber.pvd",
            "vtk/fluid_000001.vtp",
        ],
    );
}

#[test]
fn resume_refuses_a_changed_case() {
    let case = builtin("vibration", &["time.t_end=0.002"]);
    let dir = tmpdir("changed");
    run::run(&case, &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
    let text = String::from_utf8(read(&dir, "case.toml")).unwrap();
    std::fs::write(
        dir.join("case.toml"),
        text.replace("ei = 0.0028", "ei = 0.0029"),
    )
    .unwrap();
    let err = run::resume(&RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("different case"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Writes the run in `dir` as a version before case key `key` (a line's first word) would
/// have: its `case.toml` without that line, and the newest checkpoint with the hash the older
/// version wrote, of its own case.toml (this version's case, parsed from it, has the key and
/// another hash). Returns the older text.
fn write_as_before_the_key(dir: &Path, key: &str) -> String {
    use fibersph::output::checkpoint;
    let text = String::from_utf8(read(dir, "case.toml")).unwrap();
    let older: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with(key))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(older.len() < text.len(), "the case names the key");
    std::fs::write(dir.join("case.toml"), &older).unwrap();
    let (mut ck, _, _) = checkpoint::read_latest(dir).unwrap();
    assert_ne!(ck.case_hash, checkpoint::fnv1a(older.as_bytes()));
    ck.case_hash = checkpoint::fnv1a(older.as_bytes());
    checkpoint::write(dir, &ck).unwrap();
    older
}

/// A run started by a version that knew fewer case keys resumes: its `case.toml` lacks a key
/// that has since been added (at its default), and its checkpoint holds the hash of that file.
#[test]
fn resume_takes_a_case_written_before_a_key_was_added() {
    let case = builtin("vibration", &["time.t_end=0.002"]);
    let dir = tmpdir("older-case");
    run::run(&case, &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
    let older = write_as_before_the_key(&dir, "pressure_offset");
    run::resume(&RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
    // Edited otherwise, it is refused as before.
    std::fs::write(
        dir.join("case.toml"),
        older.replace("ei = 0.0028", "ei = 0.0029"),
    )
    .unwrap();
    let err = run::resume(&RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap_err();
    assert!(err.to_string().contains("different case"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The small channel of these tests: 0.1 m × 0.04 m at dx = 2 mm.
const SMALL_CHANNEL: [&str; 3] = ["domain.length=0.1", "domain.height=0.04", "domain.dx=2e-3"];

/// The built-in `channel` case made [`SMALL_CHANNEL`], with more overrides.
fn small_channel(set: &[&str]) -> Case {
    let keys: Vec<&str> = SMALL_CHANNEL.iter().chain(set).copied().collect();
    builtin("channel", &keys)
}

/// Starts `fibersph run` on the [`SMALL_CHANNEL`] into `dir`, with more `--set` overrides.
fn spawn_small_channel(dir: &Path, threads: usize, set: &[&str]) -> std::process::Child {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_fibersph"));
    cmd.args(["run", "channel", "--threads", &threads.to_string(), "--out"])
        .arg(dir);
    for s in SMALL_CHANNEL.iter().chain(set) {
        cmd.args(["--set", s]);
    }
    cmd.stderr(std::process::Stdio::null()).spawn().unwrap()
}

/// `fibersph resume DIR`, its exit status and output.
fn resume_output(dir: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_fibersph"))
        .arg("resume")
        .arg(dir)
        .output()
        .unwrap()
}

/// `fibersph resume DIR` must succeed.
fn resume_cli(dir: &Path, what: &str) {
    let out = resume_output(dir);
    assert!(
        out.status.success(),
        "{what}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Ctrl-C (SIGINT) on the command line: exit code 130, a checkpoint, `run.json` says
/// `interrupted`; `fibersph resume` then finishes the run.
#[test]
fn sigint_checkpoints_and_resume_finishes() {
    signal_checkpoints_and_resume_finishes("-INT");
}

/// SIGTERM (what a cluster scheduler sends at the end of a job's time) does the same.
#[test]
fn sigterm_checkpoints_and_resume_finishes() {
    signal_checkpoints_and_resume_finishes("-TERM");
}

fn signal_checkpoints_and_resume_finishes(signal: &str) {
    let dir = tmpdir(&format!("signal{signal}"));
    let mut child = spawn_small_channel(&dir, 1, &["time.t_end=0.3"]);
    // Wait for the run to be under way (a few series rows written).
    let start = std::time::Instant::now();
    loop {
        let rows = std::fs::read_to_string(dir.join("series.csv"))
            .map(|s| s.lines().count())
            .unwrap_or(0);
        if rows > 3 {
            break;
        }
        assert!(start.elapsed().as_secs() < 60, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let ok = std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "after kill {signal}");
    let info: serde_json::Value = serde_json::from_slice(&read(&dir, "run.json")).unwrap();
    assert_eq!(info["status"], "interrupted");
    assert!(dir.join("checkpoint/state.ckpt").is_file());
    resume_cli(&dir, "after SIGINT");
    let info: serde_json::Value = serde_json::from_slice(&read(&dir, "run.json")).unwrap();
    assert_eq!(info["status"], "finished");
    // No duplicate or missing rows: the sample times increase by sample_every.
    let series = String::from_utf8(read(&dir, "series.csv")).unwrap();
    let t: Vec<f64> = series
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    for w in t.windows(2) {
        let d = w[1] - w[0];
        assert!(
            d > 0.9e-3 && d < 1.1e-3,
            "sample spacing {d} at t = {}",
            w[0]
        );
    }
    assert!((t[t.len() - 1] - 0.3).abs() < 1e-5);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every file of a run directory (relative path → bytes) except `run.json`, which records
/// wall-clock times.
fn outputs(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut std::collections::BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                if rel != "run.json" {
                    out.insert(rel, std::fs::read(&p).unwrap());
                }
            }
        }
    }
    let mut out = std::collections::BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

fn status(dir: &Path) -> String {
    let info: serde_json::Value = serde_json::from_slice(&read(dir, "run.json")).unwrap();
    info["status"].as_str().unwrap().to_string()
}

/// kill -9 in the middle of a run, at a pseudo-random point of its progress: every file left is
/// complete, the newest checkpoint is whole (no fallback to the previous one is needed), and
/// `fibersph resume` finishes the run with outputs byte-identical to a run never killed
/// (`series.csv` cut back to the checkpoint and rewritten, the `.pvd` and every `.vtp`, the
/// final checkpoints).
#[test]
fn kill_9_mid_run_then_resume_equals_a_straight_run() {
    let set = [
        "time.t_end=0.05",
        "output.sample_every=1e-3",
        "output.checkpoint_every=2e-3",
        "output.vtk_every=2e-3",
    ];
    let rows_total = 51; // header excluded: t = 0, 1 ms, …, 50 ms
    let straight = tmpdir("kill-straight");
    let out = spawn_small_channel(&straight, 2, &set).wait().unwrap();
    assert!(out.success());
    assert_eq!(status(&straight), "finished");
    let expected = outputs(&straight);
    assert_eq!(
        String::from_utf8_lossy(&expected["series.csv"])
            .lines()
            .count(),
        rows_total + 1
    );

    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let attempts = 6;
    let mut mid_run_kills = 0;
    for attempt in 0..attempts {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        // Kill once the series holds this many rows: after the first checkpoint (t = 2 ms),
        // well before the end.
        let kill_at_rows = 5 + (seed % 36) as usize;
        let dir = tmpdir(&format!("kill{attempt}"));
        let mut child = spawn_small_channel(&dir, 2, &set);
        let start = std::time::Instant::now();
        loop {
            let rows = std::fs::read_to_string(dir.join("series.csv"))
                .map(|s| s.lines().count().saturating_sub(1))
                .unwrap_or(0);
            if rows >= kill_at_rows {
                break;
            }
            assert!(
                child.try_wait().unwrap().is_none(),
                "attempt {attempt}: the run ended before {kill_at_rows} rows"
            );
            assert!(
                start.elapsed().as_secs() < 300,
                "attempt {attempt}: no progress"
            );
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        child.kill().unwrap(); // SIGKILL
        let _ = child.wait();
        // The run was cut in the middle: it never wrote `finished`.
        assert_eq!(status(&dir), "running", "attempt {attempt}");
        mid_run_kills += 1;

        // Every row written is complete, and the file ends at a row's end.
        let s = String::from_utf8(read(&dir, "series.csv")).unwrap();
        assert!(
            s.ends_with('\n'),
            "attempt {attempt}: series.csv ends mid-row"
        );
        let width = s.lines().next().unwrap().split(',').count();
        for (i, line) in s.lines().enumerate().skip(1) {
            assert_eq!(line.split(',').count(), width, "attempt {attempt}: row {i}");
            // Columns of absent quantities (no fiber here) are empty.
            for v in line.split(',').filter(|v| !v.is_empty()) {
                v.parse::<f64>()
                    .unwrap_or_else(|e| panic!("attempt {attempt}: row {i}: {v:?}: {e}"));
            }
        }
        // The collection names only complete snapshots.
        let pvd = String::from_utf8(read(&dir, "vtk/fluid.pvd")).unwrap();
        assert!(pvd.trim_end().ends_with("</VTKFile>"), "attempt {attempt}");
        for f in pvd
            .lines()
            .filter_map(|l| l.split("file=\"").nth(1))
            .map(|r| r.split('"').next().unwrap())
        {
            let v = String::from_utf8(read(&dir.join("vtk"), f)).unwrap();
            assert!(
                v.trim_end().ends_with("</VTKFile>"),
                "attempt {attempt}: {f}"
            );
        }
        // The newest checkpoint is whole: resuming needs no fallback.
        let (ck, path, fallback) = fibersph::output::checkpoint::read_latest(&dir).unwrap();
        assert!(
            fallback.is_none(),
            "attempt {attempt}: fell back to {}: {fallback:?}",
            path.display()
        );
        assert!(ck.sim.step > 0, "attempt {attempt}");

        resume_cli(&dir, &format!("attempt {attempt}"));
        assert_eq!(status(&dir), "finished", "attempt {attempt}");
        let got = outputs(&dir);
        assert_eq!(
            got.keys().collect::<Vec<_>>(),
            expected.keys().collect::<Vec<_>>(),
            "attempt {attempt}: the files differ"
        );
        for (f, bytes) in &expected {
            assert!(
                &got[f] == bytes,
                "attempt {attempt} (killed at {kill_at_rows} rows): {f} differs from the straight run"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
    assert_eq!(mid_run_kills, attempts);
    std::fs::remove_dir_all(&straight).unwrap();
}

/// A damaged newest checkpoint: `fibersph resume` says so, continues from `prev.ckpt`, and
/// still ends byte-identical to a straight run; with both damaged it refuses, naming the file.
#[test]
fn resume_falls_back_to_the_previous_checkpoint_and_still_matches() {
    let set = [
        "time.t_end=0.03",
        "output.sample_every=1e-3",
        "output.vtk_every=0",
        "output.checkpoint_every=0.01",
    ];
    let straight = tmpdir("fb-straight");
    assert!(spawn_small_channel(&straight, 1, &set)
        .wait()
        .unwrap()
        .success());
    let expected = outputs(&straight);

    // The same case interrupted at t = 0.025 s: checkpoints at 0.02 s (`prev.ckpt`) and at
    // the interruption (`state.ckpt`).
    let dir = tmpdir("fb");
    let case = small_channel(&set);
    let flag = Arc::new(AtomicBool::new(false));
    let mut cfg = RunConfig::new(dir.clone(), 1);
    cfg.interrupt = Some(flag.clone());
    let err = run::run(&case, &cfg, &mut |p| {
        if p.t >= 0.025 {
            flag.store(true, Ordering::SeqCst);
        }
    })
    .unwrap_err();
    assert!(matches!(err, fibersph::Error::Interrupted { .. }), "{err}");
    let ck = dir.join("checkpoint");
    assert!(ck.join("prev.ckpt").is_file());
    // Damage the newest: flip one byte in its body.
    let mut bytes = std::fs::read(ck.join("state.ckpt")).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 0x40;
    std::fs::write(ck.join("state.ckpt"), &bytes).unwrap();

    let out = resume_output(&dir);
    let err_text = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err_text}");
    assert!(
        err_text.contains("resuming from the previous checkpoint"),
        "no warning about the fallback: {err_text}"
    );
    let got = outputs(&dir);
    for f in ["series.csv", "checkpoint/state.ckpt"] {
        assert!(got[f] == expected[f], "{f} differs from the straight run");
    }

    // Both damaged: a clear refusal that names the file.
    for f in ["state.ckpt", "prev.ckpt"] {
        std::fs::write(ck.join(f), b"FIBERSPH-CKPT\ngarbage").unwrap();
    }
    let out = resume_output(&dir);
    let err_text = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(err_text.contains("state.ckpt"), "{err_text}");
    std::fs::remove_dir_all(&dir).unwrap();
    std::fs::remove_dir_all(&straight).unwrap();
}

/// A run without a checkpoint (stopped before it wrote one) is refused with the command
/// that runs its case again, not with a missing file's error.
#[test]
fn resume_without_a_checkpoint_says_to_run_the_case_again() {
    use fibersph::output::checkpoint;
    let case = builtin("vibration", &["time.t_end=0.002"]);
    let dir = tmpdir("no-checkpoint");
    run::run(&case, &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
    std::fs::remove_dir_all(checkpoint::dir_of(&dir)).unwrap();
    let err = run::resume(&RunConfig::new(dir.clone(), 1), &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!("{}: no checkpoint there", dir.display()))
            && err.contains(&format!("fibersph run {}/case.toml --out", dir.display())),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A checkpoint written by another fibersph version, or in another format version, is
/// refused (not skipped for the previous one), naming the file and both versions.
#[test]
fn resume_refuses_another_version() {
    use fibersph::output::checkpoint;
    let case = builtin("vibration", &["time.t_end=0.002"]);
    let dir = tmpdir("version");
    run::run(&case, &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
    let (mut ck, _, _) = checkpoint::read_latest(&dir).unwrap();
    ck.fibersph_version = "0.0.1".into();
    checkpoint::write(&dir, &ck).unwrap();
    let err = run::resume(&RunConfig::new(dir.clone(), 1), &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("state.ckpt")
            && err.contains("fibersph 0.0.1")
            && err.contains(fibersph::VERSION),
        "{err}"
    );
    // Format version 99 in the header (bytes 14..18, after the magic).
    let path = checkpoint::dir_of(&dir).join("state.ckpt");
    let mut bytes = std::fs::read(&path).unwrap();
    bytes[14..18].copy_from_slice(&99u32.to_le_bytes());
    std::fs::write(&path, bytes).unwrap();
    let err = run::resume(&RunConfig::new(dir.clone(), 1), &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("state.ckpt")
            && err.contains("version 99")
            && err.contains(&format!("reads version {}", checkpoint::FORMAT_VERSION)),
        "{err}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `output.checkpoint_every` as wall-clock time: checkpoints come during the run, about that
/// often, each of a state the run passed through; "1h" writes only the last one.
#[test]
fn wall_clock_checkpoints_come_while_running() {
    use fibersph::output::checkpoint;
    let set = [
        "domain.length=0.1",
        "domain.height=0.04",
        "domain.dx=2e-3",
        "time.t_end=1",
        "output.vtk_every=0",
    ];
    let mut keys = set.to_vec();
    keys.push("output.checkpoint_every=\"0.3s\"");
    let case = builtin("channel", &keys);
    let dir = tmpdir("wallclock");
    let flag = Arc::new(AtomicBool::new(false));
    let mut cfg = RunConfig::new(dir.clone(), 1);
    cfg.interrupt = Some(flag.clone());
    let started = std::time::Instant::now();
    // The wall time of each step's progress call, which follows its checkpoint (if any) at once.
    let mut at = std::collections::BTreeMap::new();
    let mut seen: Vec<u64> = Vec::new(); // the steps of the checkpoints, in order
    let mut modified = None;
    let state = checkpoint::dir_of(&dir).join("state.ckpt");
    let _ = run::run(&case, &cfg, &mut |p| {
        at.insert(p.step, started.elapsed().as_secs_f64());
        let m = std::fs::metadata(&state).and_then(|m| m.modified()).ok();
        if m.is_some() && m != modified {
            modified = m;
            if let Ok((ck, _, None)) = checkpoint::read_latest(&dir) {
                if seen.last() != Some(&ck.sim.step) {
                    seen.push(ck.sim.step);
                }
            }
        }
        if seen.len() >= 4 {
            flag.store(true, Ordering::SeqCst);
        }
    });
    assert!(seen.len() >= 4, "checkpoints seen at steps {seen:?}");
    // Each of a step the run passed through, written when 0.3 s of wall time had passed since
    // the one before (the write itself takes part of it).
    let times: Vec<f64> = seen
        .iter()
        .map(|s| {
            *at.get(s)
                .unwrap_or_else(|| panic!("checkpoint of step {s} never run"))
        })
        .collect();
    for w in times.windows(2) {
        let gap = w[1] - w[0];
        assert!(gap > 0.25 && gap < 3.0, "steps {seen:?} at {times:?} s");
    }
    std::fs::remove_dir_all(&dir).unwrap();

    let mut keys = set.to_vec();
    keys[3] = "time.t_end=0.02";
    keys.push("output.checkpoint_every=\"1h\"");
    let case = builtin("channel", &keys);
    let mut during = false;
    let report = run::run(&case, &RunConfig::new(dir.clone(), 1), &mut |_| {
        during |= checkpoint::dir_of(&dir).join("state.ckpt").exists();
    })
    .unwrap();
    assert!(!during, "a checkpoint before an hour had passed");
    let (ck, _, _) = checkpoint::read_latest(&dir).unwrap();
    assert_eq!(ck.sim.step, report.steps);
    assert!(!checkpoint::dir_of(&dir).join("prev.ckpt").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `resume --set time.t_end=…` continues a finished run to a later end, byte-identical to a
/// straight run to that end, and records the change in `run.json`; `resume --out` branches a
/// run with a key of the scheme changed, leaving the source as it was, the branch's rows up to
/// the checkpoint the source's own and the later ones its own; a key that would build other
/// particles is refused.
#[test]
fn a_run_continues_to_a_later_end_and_branches_with_a_changed_key() {
    use fibersph::run::Continuation;
    let with = |t_end: &str| {
        small_channel(&[
            "output.sample_every=5e-4",
            "output.vtk_every=0",
            "output.checkpoint_every=3e-3",
            t_end,
        ])
    };
    let continued = |dir: &Path, set: &[&str], from: Option<&Path>| {
        let how = Continuation {
            set: set.iter().map(|s| s.to_string()).collect(),
            from: from.map(Path::to_path_buf),
        };
        run::resume_with(&RunConfig::new(dir.to_path_buf(), 1), &how, &mut |_| {})
    };
    let ran = |t_end: &str, tag: &str| {
        let dir = tmpdir(tag);
        run::run(&with(t_end), &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
        dir
    };
    let straight = ran("time.t_end=0.01", "continue-straight");
    let short = ran("time.t_end=0.005", "continue-short");
    let short_series = String::from_utf8(read(&short, "series.csv")).unwrap();

    // A branch with 1.5 times the viscosity, continued to a later end: from the checkpoint of
    // the time loop at 3 ms, the one before the end's.
    let branch = tmpdir("continue-branch");
    continued(
        &branch,
        &[
            "time.t_end=0.01",
            "fluid.viscosity=0.006",
            "output.vtk_every=2e-3",
        ],
        Some(&short),
    )
    .unwrap();
    // Snapshots switched on at the branch: due from the next multiple, 4 / 6 / 8 / 10 ms
    // (after the one of the start).
    let pvd = String::from_utf8(read(&branch, "vtk/fluid.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 5, "{pvd}");
    assert!(branch.join("vtk/fluid_000004.vtp").is_file());
    assert_eq!(
        String::from_utf8(read(&short, "series.csv")).unwrap(),
        short_series,
        "the source is left as it was"
    );
    let info: serde_json::Value = serde_json::from_slice(&read(&branch, "run.json")).unwrap();
    assert_eq!(info["status"], "finished");
    let change = &info["changes"][0];
    assert_eq!(change["set"][1], "fluid.viscosity=0.006");
    assert_eq!(change["from"], short.display().to_string());
    // From the checkpoint of the time loop at 3 ms, not the end's (after its end sample).
    let t0 = change["t"].as_f64().unwrap();
    assert!((t0 - 0.003).abs() < 5e-6, "{change}");
    let branch_series = String::from_utf8(read(&branch, "series.csv")).unwrap();
    let straight_series = String::from_utf8(read(&straight, "series.csv")).unwrap();
    let time = |l: &str| l.split(',').next().unwrap().parse::<f64>().unwrap();
    let upto = |s: &str| {
        s.lines()
            .take_while(|l| l.starts_with('t') || time(l) <= t0 + 1e-9)
            .count()
    };
    let rows = upto(&short_series);
    assert!(rows > 5, "{rows} rows to the checkpoint");
    assert_eq!(upto(&branch_series), rows);
    let head = |s: &str| s.lines().take(rows).map(String::from).collect::<Vec<_>>();
    assert_eq!(head(&branch_series), head(&short_series));
    assert_eq!(head(&straight_series), head(&short_series));
    let after = |s: &str| s.lines().skip(rows).map(String::from).collect::<Vec<_>>();
    let (b, s) = (after(&branch_series), after(&straight_series));
    assert_eq!(b.len(), s.len(), "the same sample times");
    assert!(b.len() > 5);
    if let Some((x, y)) = b.iter().zip(&s).find(|(x, y)| x == y) {
        panic!("another viscosity, the same row:\n{x}\n{y}");
    }
    let case = String::from_utf8(read(&branch, "case.toml")).unwrap();
    assert!(case.contains("viscosity = 0.006"), "{case}");
    // Into a directory that holds a run: refused.
    let err = continued(&branch, &[], Some(&short)).unwrap_err();
    assert!(err.to_string().contains("already holds a run"), "{err}");

    // A key that builds other particles: refused, the run untouched.
    let err = continued(&short, &["domain.dx=2.5e-3"], None).unwrap_err();
    assert!(err.to_string().contains("builds other particles"), "{err}");
    assert_eq!(
        String::from_utf8(read(&short, "series.csv")).unwrap(),
        short_series
    );

    // The short run continued in place to the straight run's end: the straight run.
    continued(&short, &["time.t_end=0.01"], None).unwrap();
    for f in ["series.csv", "checkpoint/state.ckpt"] {
        assert!(read(&short, f) == read(&straight, f), "{f} differs");
    }
    let info: serde_json::Value = serde_json::from_slice(&read(&short, "run.json")).unwrap();
    assert_eq!(info["changes"].as_array().unwrap().len(), 1);
    assert_eq!(info["changes"][0]["set"][0], "time.t_end=0.01");
    assert!(info["changes"][0]["from"].is_null());
    for d in [straight, short, branch] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

/// A run started before a key's default changed (its `case.toml` lacks the key) resumes with
/// the value it ran with: δ-SPH became the default, and a run of the paper's scheme written
/// without `fluid.density_diffusion` must not continue with it. Resumed, it ends
/// byte-identical to a straight run without the diffusion; the same state continued with
/// δ = 0.1 (what the new default alone would have given) differs, so the comparison sees it.
#[test]
fn a_run_started_before_a_default_changed_resumes_with_its_old_value() {
    use fibersph::run::Continuation;
    let case = small_channel(&[
        "output.sample_every=5e-4",
        "output.vtk_every=0",
        "fluid.density_diffusion=0",
        "time.t_end=0.01",
    ]);
    let straight = tmpdir("older-default-straight");
    run::run(&case, &RunConfig::new(straight.clone(), 1), &mut |_| {}).unwrap();
    // Interrupted at step 700 of about 2,000, its case.toml then written as the version
    // before the key would have (without the line) and the checkpoint's hash with it.
    let older_run = |tag: &str| {
        let dir = tmpdir(tag);
        let flag = Arc::new(AtomicBool::new(false));
        let mut cfg = RunConfig::new(dir.clone(), 1);
        cfg.interrupt = Some(flag.clone());
        run::run(&case, &cfg, &mut |p| {
            if p.step == 700 {
                flag.store(true, Ordering::SeqCst);
            }
        })
        .unwrap_err();
        let older = write_as_before_the_key(&dir, "density_diffusion");
        assert_eq!(
            fibersph::case::older_defaults(&older),
            vec!["fluid.density_diffusion=0.0".to_string()]
        );
        dir
    };
    let resumed = older_run("older-default-resumed");
    run::resume(&RunConfig::new(resumed.clone(), 1), &mut |_| {}).unwrap();
    assert!(
        read(&straight, "series.csv") == read(&resumed, "series.csv"),
        "the resumed run of the paper's scheme is not the straight one"
    );
    let with_delta = older_run("older-default-delta");
    let how = Continuation {
        set: vec!["fluid.density_diffusion=0.1".into()],
        from: None,
    };
    run::resume_with(&RunConfig::new(with_delta.clone(), 1), &how, &mut |_| {}).unwrap();
    assert!(
        read(&straight, "series.csv") != read(&with_delta, "series.csv"),
        "continued with delta-SPH, the run must differ from the paper's scheme"
    );
    for d in [straight, resumed, with_delta] {
        std::fs::remove_dir_all(&d).unwrap();
    }
}
