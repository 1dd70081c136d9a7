//! The regression guard: a short coarse coupled run against its stored reference series,
//! within tolerances from the measured run-to-run spread.
//!
//! The run is the demo (the 3.3 cm fiber's channel) at dx = 5 mm with a 3.5 cm fiber (a whole
//! number of segments) to t = 0.2 s. The spread is that of three runs with the fiber's centre
//! moved by −1e-9, +1e-9 and +2e-9 m: a change of summation order perturbs the run far less
//! than that and stays inside; a change of the physics moves it far more and fails.
//!
//! After a deliberate change of the physics, write the reference again (four runs, about a
//! minute) and say in the commit why it moved:
//! `FIBERSPH_BLESS=1 cargo test --release --test regression`.

use fibersph::case::{self, Case};
use fibersph::run::{self, RunConfig};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

const REFERENCE: &str = "tests/reference/demo_5mm.json";
/// The compared quantities (series.csv columns). The sample times are compared too: they
/// are those of the first step at or past each 1 ms, and the steps follow |u|max.
const COLUMNS: [&str; 6] = ["t", "u_mean", "drag_x", "wall_force_x", "end1_x", "end1_y"];
/// Compared every 10 ms.
const EVERY_ROWS: usize = 10;
/// The tolerance: this many times the spread of the nudged runs at that time ...
const SPREAD_FACTOR: f64 = 10.0;
/// ... plus this fraction of the column's largest magnitude over the run (where the spread is
/// zero: a floor far above rounding, far below any change of the physics).
const FLOOR: f64 = 1e-9;
const NUDGES: [f64; 3] = [-1e-9, 1e-9, 2e-9];

fn overrides(nudge: f64) -> Vec<String> {
    vec![
        "domain.dx=5e-3".into(),
        "fiber.0.length=0.035".into(),
        "time.t_end=0.2".into(),
        "output.vtk_every=0".into(),
        "output.sample_every=1e-3".into(),
        format!("fiber.0.center=[{}, 0.045]", 0.1 + nudge),
    ]
}

fn case_with(nudge: f64, extra: &[&str]) -> Case {
    let mut set = overrides(nudge);
    set.extend(extra.iter().map(|s| s.to_string()));
    case::parse(case::builtin("demo").unwrap(), "demo", &set).unwrap()
}

/// Runs `case` and returns its time column and the compared columns, every `EVERY_ROWS` rows.
fn series(case: &Case, tag: &str) -> (Vec<f64>, Vec<Vec<f64>>) {
    let dir: PathBuf =
        std::env::temp_dir().join(format!("fibersph-regression-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    run::run(case, &RunConfig::new(dir.clone(), 1), &mut |_| {}).unwrap();
    let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let index = |name: &str| {
        header
            .iter()
            .position(|h| h.starts_with(&format!("{name} [")))
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .step_by(EVERY_ROWS)
        .map(|l| l.split(',').collect())
        .collect();
    let t = rows
        .iter()
        .map(|r| r[index("t")].parse().unwrap())
        .collect();
    let cols = COLUMNS
        .iter()
        .map(|c| rows.iter().map(|r| r[index(c)].parse().unwrap()).collect())
        .collect();
    (t, cols)
}

/// Runs the reference and the nudged runs and writes the reference file.
fn bless(path: &Path) {
    let (t, reference) = series(&case_with(0.0, &[]), "reference");
    let nudged: Vec<Vec<Vec<f64>>> = NUDGES
        .iter()
        .enumerate()
        .map(|(k, &n)| series(&case_with(n, &[]), &format!("nudge{k}")).1)
        .collect();
    let mut columns = serde_json::Map::new();
    for (c, name) in COLUMNS.iter().enumerate() {
        let spread: Vec<f64> = (0..t.len())
            .map(|i| {
                let all = nudged.iter().map(|r| r[c][i]).chain([reference[c][i]]);
                let (lo, hi) = all.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                });
                hi - lo
            })
            .collect();
        columns.insert(
            name.to_string(),
            json!({ "value": reference[c], "spread": spread }),
        );
    }
    let doc = json!({
        "about": "tests/regression.rs: the demo at dx = 5 mm, 3.5 cm fiber, to t = 0.2 s; \
                  spread = max - min over the reference and the runs with the fiber's centre \
                  moved by the nudges [m]",
        "overrides": overrides(0.0),
        "nudges_m": NUDGES,
        "fibersph_version": fibersph::VERSION,
        "t": t,
        "columns": columns,
    });
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, serde_json::to_string_pretty(&doc).unwrap() + "\n").unwrap();
}

/// The worst ratio |ours − reference| / tolerance over all times and columns, with where.
fn worst_ratio(reference: &Value, t: &[f64], ours: &[Vec<f64>]) -> (f64, String) {
    assert_eq!(
        reference["t"].as_array().map(Vec::len),
        Some(t.len()),
        "number of compared times"
    );
    let mut worst = (0.0, String::new());
    for (c, name) in COLUMNS.iter().enumerate() {
        let col = &reference["columns"][name];
        let value: Vec<f64> = serde_json::from_value(col["value"].clone()).unwrap();
        let spread: Vec<f64> = serde_json::from_value(col["spread"].clone()).unwrap();
        let scale = value.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..t.len() {
            let tol = SPREAD_FACTOR * spread[i] + FLOOR * scale;
            let ratio = (ours[c][i] - value[i]).abs() / tol;
            if ratio > worst.0 {
                worst = (
                    ratio,
                    format!(
                        "{name} at t = {:.3} s: {} against {} (spread {:.2e}, tolerance {tol:.2e})",
                        t[i], ours[c][i], value[i], spread[i]
                    ),
                );
            }
        }
    }
    worst
}

fn load_reference() -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(REFERENCE);
    // Written once per process: both tests load the reference, side by side.
    static BLESSED: std::sync::Once = std::sync::Once::new();
    if std::env::var_os("FIBERSPH_BLESS").is_some() {
        BLESSED.call_once(|| bless(&path));
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (write it with FIBERSPH_BLESS=1 cargo test --release --test regression)",
            path.display()
        )
    });
    serde_json::from_str(&text).unwrap()
}

/// The guard: the run stays within its stored reference.
#[test]
fn demo_5mm_stays_within_the_nudge_spread_of_its_reference() {
    let reference = load_reference();
    let (t, ours) = series(&case_with(0.0, &[]), "guard");
    let (ratio, at) = worst_ratio(&reference, &t, &ours);
    eprintln!("worst: {ratio:.3e} × the tolerance, {at}");
    assert!(
        ratio <= 1.0,
        "the physics moved beyond the run-to-run spread: {at} ({ratio:.3e} × the tolerance). \
         If the change is meant, write the reference again (see tests/regression.rs)"
    );
}

/// The guard lets through what is smaller than the spread it was set from (the fiber moved by
/// 3e-10 m, a perturbation like that of a changed summation order, only larger), and is not
/// blind: a 1 % error in the viscosity, or 1 % in the fiber's bending stiffness, takes the run
/// far outside it (reached: 1.2e6 and 2.2e4 times the tolerance against the reference written
/// with δ-SPH as the default).
#[test]
fn regression_guard_passes_a_smaller_nudge_and_catches_small_errors() {
    let reference = load_reference();
    let (t, ours) = series(&case_with(3e-10, &[]), "small-nudge");
    let (ratio, at) = worst_ratio(&reference, &t, &ours);
    eprintln!("nudge 3e-10 m: worst {ratio:.3e} × the tolerance, {at}");
    assert!(ratio <= 1.0, "a nudge of 3e-10 m fails: {at}");
    for (wrong, what) in [
        ("fluid.viscosity=0.00404", "viscosity +1 %"),
        ("fiber.0.ei=2.828e-3", "EI +1 %"),
    ] {
        let (t, ours) = series(&case_with(0.0, &[wrong]), "wrong");
        let (ratio, at) = worst_ratio(&reference, &t, &ours);
        eprintln!("{what}: worst {ratio:.3e} × the tolerance, {at}");
        assert!(
            ratio > 10.0,
            "{what} is not caught: worst {at}, {ratio:.3e} × tolerance"
        );
    }
}
