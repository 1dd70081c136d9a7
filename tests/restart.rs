//! Long runs that survive: checkpoint, interrupt, resume — bit-identical to a straight run.

use fibersph::case::{self, Case};
use fibersph::run::{self, RunConfig};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

fn builtin(name: &str, set: &[&str]) -> Case {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    case::parse(case::builtin(name).unwrap(), name, &set).unwrap()
}

fn tmpdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fibersph-restart-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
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
    let case = builtin(
        "channel",
        &[
            "domain.length=0.1",
            "domain.height=0.04",
            "domain.dx=2e-3",
            "time.t_end=0.01",
            "output.sample_every=5e-4",
            "output.vtk_every=4e-3",
            "output.checkpoint_every=3e-3",
        ],
    );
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

/// Starts `fibersph run` on a 0.1 m × 0.04 m channel at dx = 2 mm into `dir`, with more
/// `--set` overrides.
fn spawn_small_channel(dir: &Path, threads: usize, set: &[&str]) -> std::process::Child {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_fibersph"));
    cmd.args(["run", "channel", "--threads", &threads.to_string(), "--out"])
        .arg(dir);
    for s in ["domain.length=0.1", "domain.height=0.04", "domain.dx=2e-3"]
        .iter()
        .chain(set)
    {
        cmd.args(["--set", s]);
    }
    cmd.stderr(std::process::Stdio::null()).spawn().unwrap()
}

/// `fibersph resume DIR` must succeed.
fn resume_cli(dir: &Path, what: &str) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_fibersph"))
        .arg("resume")
        .arg(dir)
        .output()
        .unwrap();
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
    let dir = tmpdir("sigint");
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
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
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

/// kill -9 at pseudo-random moments never leaves an unparseable `series.csv`, `.pvd`, `.vtp` or
/// checkpoint, and `resume` finishes the run after each kill.
#[test]
fn kill_9_leaves_valid_files() {
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    for attempt in 0..8 {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let wait_ms = 150 + seed % 900;
        let dir = tmpdir(&format!("kill{attempt}"));
        let mut child = spawn_small_channel(
            &dir,
            2,
            &[
                "time.t_end=0.05",
                "output.checkpoint_every=2e-3",
                "output.vtk_every=2e-3",
            ],
        );
        std::thread::sleep(std::time::Duration::from_millis(wait_ms));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        // Every file that exists is complete.
        if let Ok(s) = std::fs::read_to_string(dir.join("series.csv")) {
            for (i, line) in s.lines().enumerate().skip(1) {
                assert_eq!(
                    line.split(',').count(),
                    20,
                    "attempt {attempt}: row {i} is partial"
                );
                line.split(',').next().unwrap().parse::<f64>().unwrap();
            }
            assert!(s.is_empty() || s.ends_with('\n'));
        }
        if let Ok(p) = std::fs::read_to_string(dir.join("vtk/fluid.pvd")) {
            assert!(
                p.trim_end().ends_with("</VTKFile>"),
                "attempt {attempt}: pvd incomplete"
            );
            for f in p
                .lines()
                .filter_map(|l| l.split("file=\"").nth(1))
                .map(|r| r.split('"').next().unwrap())
            {
                let v = std::fs::read_to_string(dir.join("vtk").join(f)).unwrap();
                assert!(
                    v.trim_end().ends_with("</VTKFile>"),
                    "attempt {attempt}: {f} incomplete"
                );
            }
        }
        if dir.join("checkpoint/state.ckpt").exists() {
            fibersph::output::checkpoint::read_latest(&dir).unwrap();
            resume_cli(&dir, &format!("attempt {attempt}"));
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
