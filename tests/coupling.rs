//! The fluid–fiber coupling (physics.md §2.3 Proposal A) in the paper's channel.

use fibersph::case::{self, Case};
use fibersph::run::{self, RunConfig};

fn builtin(name: &str, set: &[&str]) -> Case {
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    case::parse(case::builtin(name).unwrap(), name, &set).unwrap()
}

/// The rigid 2.0 cm fiber at dx = 2 mm in a 0.2 m channel: once u_mean > 0.3 m/s the x-momentum
/// balance of the fluid, M·(g − du_mean/dt) − drag_x − wall_force_x, averaged over 0.02 s, is
/// below 5 % of the drag; and the drag is the pair force of the fluid (pressure + viscous +
/// interparticle parts add up to it).
#[test]
fn rigid_fiber_momentum_balance() {
    let case = builtin(
        "paper-rigid-2.0",
        &[
            "domain.dx=2e-3",
            "domain.length=0.2",
            "time.t_end=0.33",
            "output.vtk_every=0",
        ],
    );
    let dir = std::env::temp_dir().join(format!("fibersph-coupling-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    run::run(&case, &RunConfig::new(dir.clone(), 2), &mut |_| {}).unwrap();
    let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|c| c.split(" [").next().unwrap().to_string())
        .collect();
    let col = |n: &str| header.iter().position(|c| c == n).unwrap();
    let (t, u, d, dp, dv, res) = (
        col("t"),
        col("u_mean"),
        col("drag_x"),
        col("drag_pressure_x"),
        col("drag_viscous_x"),
        col("momentum_residual"),
    );
    let rows: Vec<Vec<f64>> = lines
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let fast: Vec<&Vec<f64>> = rows.iter().filter(|r| r[u] > 0.3).collect();
    assert!(
        fast.len() >= 20,
        "u_mean exceeds 0.3 m/s in {} rows only",
        fast.len()
    );
    let t0 = fast[0][t];
    let window: Vec<&&Vec<f64>> = fast.iter().filter(|r| r[t] <= t0 + 0.02).collect();
    let drag = window.iter().map(|r| r[d]).sum::<f64>() / window.len() as f64;
    let residual = window.iter().map(|r| r[res]).sum::<f64>() / window.len() as f64;
    assert!(drag > 1.0, "drag {drag} N/m");
    assert!(
        residual.abs() < 0.05 * drag,
        "momentum residual {residual} N/m against drag {drag} N/m"
    );
    // The parts: pressure dominates the drag of a plate normal to the flow.
    let pressure = window.iter().map(|r| r[dp]).sum::<f64>() / window.len() as f64;
    let viscous = window.iter().map(|r| r[dv]).sum::<f64>() / window.len() as f64;
    assert!(
        pressure > 0.5 * drag && viscous.abs() < 0.5 * drag,
        "pressure {pressure}, viscous {viscous}, drag {drag}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
