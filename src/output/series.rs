//! `series.csv` (one row per sample; header cells `name [unit]`) and `profile.csv`.
//!
//! Columns that do not apply to a case (the fiber columns when there is no fiber, the drag in
//! vacuum) are written empty; `drag_*` is the fluid force on all fibers, `profile_length` and
//! `end*` describe the first fiber. `momentum_residual` checks the x-momentum balance of the fluid
//! between consecutive samples: M·(ḡ − Δu_mean/Δt) − drag_x − wall_force_x, with ḡ the
//! trapezoidal mean of g; it is empty in the first row. The force columns (`wall_force_*`,
//! `drag_*`) are means over the interval since the previous row, integrated over every step
//! (instantaneous in the first row), so that forces fluctuating faster than the sample
//! interval are not aliased.

use crate::sim::{ProfileBin, Sample};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Header of `series.csv`.
pub const SERIES_COLUMNS: &[&str] = &[
    "t [s]",
    "step [-]",
    "dt [s]",
    "g_x [m/s^2]",
    "u_mean [m/s]",
    "u_max [m/s]",
    "kinetic_energy [J/m]",
    "density_error_max [-]",
    "wall_force_x [N/m]",
    "wall_force_y [N/m]",
    "drag_x [N/m]",
    "drag_y [N/m]",
    "drag_pressure_x [N/m]",
    "drag_viscous_x [N/m]",
    "profile_length [m]",
    "end1_x [m]",
    "end1_y [m]",
    "end2_x [m]",
    "end2_y [m]",
    "momentum_residual [N/m]",
];

/// The momentum residual between two samples [N per m] (drag = 0 without fibers).
pub fn momentum_residual(prev: &Sample, cur: &Sample) -> Option<f64> {
    let dt = cur.t - prev.t;
    if dt <= 0.0 {
        return None;
    }
    let m = 0.5 * (prev.fluid_mass + cur.fluid_mass);
    let g = 0.5 * (prev.g_x + cur.g_x);
    // The force columns of a row are means over the interval ending there.
    let drag = cur.drag.map_or(0.0, |d| d.x);
    Some(m * (g - (cur.u_mean - prev.u_mean) / dt) - drag - cur.wall_force_x)
}

/// Keeps the first `lines` lines of `path` (header and rows, dropping a partial last line),
/// atomically, and opens it for appending.
pub fn reopen_truncated(path: &Path, lines: u64) -> std::io::Result<File> {
    let text = std::fs::read_to_string(path)?;
    let mut keep = String::new();
    for line in text.split_inclusive('\n').take(lines as usize) {
        if line.ends_with('\n') {
            keep.push_str(line);
        }
    }
    let got = keep.lines().count() as u64;
    if got != lines {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "{} has {got} complete lines, the checkpoint expects {lines}",
                path.display()
            ),
        ));
    }
    super::write_atomic(path, keep.as_bytes())?;
    std::fs::OpenOptions::new().append(true).open(path)
}

/// Appends rows to `series.csv`.
pub struct SeriesWriter {
    out: csv::Writer<BufWriter<File>>,
    last: Option<Sample>,
    rows: u64,
}

impl SeriesWriter {
    /// Creates `path` with its header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut out = csv::Writer::from_writer(BufWriter::new(File::create(path)?));
        out.write_record(SERIES_COLUMNS)?;
        out.flush()?;
        Ok(Self {
            out,
            last: None,
            rows: 0,
        })
    }

    /// Continues `path` after its first `rows` rows, the last of which was `last`.
    pub fn resume(path: &Path, rows: u64, last: Option<Sample>) -> std::io::Result<Self> {
        let f = reopen_truncated(path, rows + 1)?;
        Ok(Self {
            out: csv::Writer::from_writer(BufWriter::new(f)),
            last,
            rows,
        })
    }

    /// Rows written so far (without the header).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The last row written.
    pub fn last(&self) -> Option<Sample> {
        self.last
    }

    /// Writes one row and flushes it.
    pub fn write(&mut self, s: &Sample) -> std::io::Result<()> {
        let g = |v: f64| format!("{v:.9e}");
        let residual = self
            .last
            .as_ref()
            .and_then(|p| momentum_residual(p, s))
            .map(g)
            .unwrap_or_default();
        let f = s.fiber;
        let drag = |v: fn(&crate::fluid::rates::Drag) -> f64| {
            s.drag.as_ref().map(v).map(g).unwrap_or_default()
        };
        let fib = |v: fn(&crate::fiber::chains::TipState) -> f64| {
            f.as_ref().map(v).map(g).unwrap_or_default()
        };
        let row = [
            g(s.t),
            s.step.to_string(),
            g(s.dt),
            g(s.g_x),
            g(s.u_mean),
            g(s.u_max),
            g(s.kinetic_energy),
            g(s.density_error_max),
            g(s.wall_force_x),
            g(s.wall_force_y),
            drag(|d| d.x),
            drag(|d| d.y),
            drag(|d| d.pressure_x),
            drag(|d| d.viscous_x),
            fib(|f| f.profile_length),
            fib(|f| f.end1[0]),
            fib(|f| f.end1[1]),
            fib(|f| f.end2[0]),
            fib(|f| f.end2[1]),
            residual,
        ];
        self.out.write_record(&row)?;
        self.out.flush()?;
        self.last = Some(*s);
        self.rows += 1;
        Ok(())
    }
}

/// An append-only CSV file of whole rows, flushed per write, that counts its rows.
struct RowFile {
    out: BufWriter<File>,
    rows: u64,
}

impl RowFile {
    fn create(path: &Path, header: &str) -> std::io::Result<Self> {
        let mut out = BufWriter::new(File::create(path)?);
        writeln!(out, "{header}")?;
        out.flush()?;
        Ok(Self { out, rows: 0 })
    }

    /// Continues `path` after its first `rows` rows, if its header is one of `headers`
    /// (returns which); refuses any other (rows of two layouts under one header would be lost
    /// to every reader).
    fn resume(path: &Path, rows: u64, headers: &[&str]) -> std::io::Result<(Self, usize)> {
        let mut first = String::new();
        std::io::BufRead::read_line(&mut std::io::BufReader::new(File::open(path)?), &mut first)?;
        let Some(which) = headers.iter().position(|h| first.trim_end() == *h) else {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "its columns are not this version's (header {:?}, expected {:?}): \
                     continue the run with the version that started it",
                    first.trim_end(),
                    headers[0]
                ),
            ));
        };
        let file = Self {
            out: BufWriter::new(reopen_truncated(path, rows + 1)?),
            rows,
        };
        Ok((file, which))
    }

    /// Appends `text` (`rows` whole lines) in one write and flushes.
    fn append(&mut self, text: &str, rows: u64) -> std::io::Result<()> {
        self.out.write_all(text.as_bytes())?;
        self.rows += rows;
        self.out.flush()
    }
}

/// Appends binned profiles to `profile.csv`: `t [s]`, `y [m]` (bin centre), `u_x [m/s]`,
/// `count [-]`, `y_mean [m]` (mean height of the bin's particles), `v_rms [m/s]` (RMS of u_y).
pub struct ProfileWriter(RowFile);

impl ProfileWriter {
    /// The header line.
    pub const HEADER: &'static str = "t [s],y [m],u_x [m/s],count [-],y_mean [m],v_rms [m/s]";

    /// Creates `path` with its header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        RowFile::create(path, Self::HEADER).map(Self)
    }

    /// Continues `path` after its first `rows` rows.
    pub fn resume(path: &Path, rows: u64) -> std::io::Result<Self> {
        RowFile::resume(path, rows, &[Self::HEADER]).map(|(f, _)| Self(f))
    }

    /// Rows written (without the header).
    pub fn rows(&self) -> u64 {
        self.0.rows
    }

    /// Writes the profile at time `t` and flushes.
    pub fn write(&mut self, t: f64, bins: &[ProfileBin]) -> std::io::Result<()> {
        let mut buf = String::new();
        for b in bins {
            buf.push_str(&format!(
                "{t:.9e},{:.9e},{:.9e},{},{:.9e},{:.9e}\n",
                b.y, b.u_x, b.count, b.y_mean, b.v_rms
            ));
        }
        self.0.append(&buf, bins.len() as u64)
    }
}

/// Appends fiber particle states to `fiber.csv`: `t [s]`, `fiber [-]`, `index [-]`, `x [m]`,
/// `y [m]`, `vx [m/s]`, `vy [m/s]`, `fx [N/m]`, `fy [N/m]` (tension + bending + external),
/// `fluid_x [N/m]`, `fluid_y [N/m]` (the fluid's force F^D of Eq. 14 on the particle; their sum
/// over a fiber is its drag), all at the sample's step. A run started before the fluid
/// columns existed continues in its own layout.
pub struct FiberWriter {
    file: RowFile,
    /// Whether the rows carry `fluid_x`, `fluid_y`.
    fluid: bool,
}

impl FiberWriter {
    /// The header line.
    pub const HEADER: &'static str = "t [s],fiber [-],index [-],x [m],y [m],vx [m/s],vy [m/s],\
                                      fx [N/m],fy [N/m],fluid_x [N/m],fluid_y [N/m]";
    /// The header of the files written before the fluid columns.
    const EARLIER: &'static str =
        "t [s],fiber [-],index [-],x [m],y [m],vx [m/s],vy [m/s],fx [N/m],fy [N/m]";

    /// Creates `path` with its header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let file = RowFile::create(path, Self::HEADER)?;
        Ok(Self { file, fluid: true })
    }

    /// Continues `path` after its first `rows` rows, in its layout (this version's or the
    /// earlier one without the fluid columns).
    pub fn resume(path: &Path, rows: u64) -> std::io::Result<Self> {
        let (file, which) = RowFile::resume(path, rows, &[Self::HEADER, Self::EARLIER])?;
        Ok(Self {
            file,
            fluid: which == 0,
        })
    }

    /// Rows written (without the header).
    pub fn rows(&self) -> u64 {
        self.file.rows
    }

    /// Writes every fiber particle at time `t` and flushes.
    pub fn write(
        &mut self,
        t: f64,
        fibers: &crate::fiber::chains::Fibers,
        p: &crate::particles::Particles,
    ) -> std::io::Result<()> {
        let mut buf = String::new();
        let mut rows = 0;
        for (c, ch) in fibers.chains.iter().enumerate() {
            let (x, y) = fibers.positions(c, p);
            for k in 0..x.len() {
                let i = fibers.index(c, k);
                buf.push_str(&format!(
                    "{t:.9e},{c},{k},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e}",
                    x[k].rem_euclid(fibers.period()),
                    y[k],
                    p.vx[i],
                    p.vy[i],
                    ch.force[k][0],
                    ch.force[k][1],
                ));
                if self.fluid {
                    buf.push_str(&format!(",{:.9e},{:.9e}", ch.fluid[k][0], ch.fluid[k][1]));
                }
                buf.push('\n');
                rows += 1;
            }
        }
        self.file.append(&buf, rows)
    }
}

/// Whether `series.csv` column `name` (its header cell) holds means over the interval since the
/// previous row (the forces and the momentum residual) rather than the value at the row's time.
pub fn is_interval_mean(name: &str) -> bool {
    name.starts_with("wall_force_")
        || name.starts_with("drag_")
        || name.starts_with("momentum_residual")
}

/// A `series.csv` text thinned to one row per `every` seconds, with the meaning of every
/// column kept: the first row, then the first row at or past each multiple of `every`, and the
/// last row. A kept row's values at its time (t, u_mean, the fiber's ends, …) are copied as
/// written; its interval means ([`is_interval_mean`]) are the time-weighted means of the rows
/// since the previous kept row, so the impulse of every force over the run is unchanged. Empty
/// cells are left out of a mean (a mean of none is empty). The record of a long run
/// (`fibersph paper --record`) keeps its series this way.
pub fn thin(text: &str, every: f64) -> Result<String, String> {
    if !(every > 0.0 && every.is_finite()) {
        return Err(format!(
            "the thinning interval must be a positive time in s, got {every}"
        ));
    }
    let mut lines = text.lines();
    let header = lines.next().ok_or("an empty series")?;
    let names: Vec<&str> = header
        .split(',')
        .map(|c| c.split(" [").next().unwrap_or(c))
        .collect();
    if names.first() != Some(&"t") {
        return Err(format!("the first column is not t [s]: {header:?}"));
    }
    let mean: Vec<bool> = names.iter().map(|n| is_interval_mean(n)).collect();
    let mut out = String::with_capacity(text.len() / 4);
    out.push_str(header);
    out.push('\n');
    // Per column: the sum of dt·value and of dt over the rows since the last kept row.
    let mut sum = vec![(0.0_f64, 0.0_f64); names.len()];
    let (mut t_prev, mut bucket, mut pending): (Option<f64>, i64, Option<Vec<&str>>) =
        (None, 0, None);
    let emit = |out: &mut String, cells: &[&str], sum: &mut [(f64, f64)]| {
        for (k, cell) in cells.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            if mean[k] {
                let (vs, ws) = sum[k];
                if ws > 0.0 {
                    out.push_str(&format!("{:.9e}", vs / ws));
                }
            } else {
                out.push_str(cell);
            }
        }
        out.push('\n');
        sum.iter_mut().for_each(|s| *s = (0.0, 0.0));
    };
    for (n, line) in lines.enumerate() {
        if line.is_empty() {
            continue;
        }
        let cells: Vec<&str> = line.split(',').collect();
        if cells.len() != names.len() {
            return Err(format!(
                "row {}: {} cells, the header has {}",
                n + 1,
                cells.len(),
                names.len()
            ));
        }
        let t: f64 = cells[0]
            .parse()
            .map_err(|e| format!("row {}: t {:?}: {e}", n + 1, cells[0]))?;
        let Some(tp) = t_prev else {
            // The first row: instantaneous forces, kept as it is.
            out.push_str(line);
            out.push('\n');
            t_prev = Some(t);
            bucket = (t / every + 1e-9).floor() as i64;
            continue;
        };
        let dt = t - tp;
        if dt <= 0.0 {
            return Err(format!("row {}: t = {t} s does not increase", n + 1));
        }
        for (k, cell) in cells.iter().enumerate() {
            if mean[k] && !cell.is_empty() {
                let v: f64 = cell
                    .parse()
                    .map_err(|e| format!("row {}: {} {cell:?}: {e}", n + 1, names[k]))?;
                sum[k].0 += dt * v;
                sum[k].1 += dt;
            }
        }
        t_prev = Some(t);
        let b = (t / every + 1e-9).floor() as i64;
        if b > bucket {
            bucket = b;
            emit(&mut out, &cells, &mut sum);
            pending = None;
        } else {
            pending = Some(cells);
        }
    }
    if let Some(cells) = pending {
        emit(&mut out, &cells, &mut sum);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A series every 1 ms (a little past the grid, as a run's rows are) with drag_x = k and
    /// the residual k in row k (empty in the first), u_mean = 2k, the lift empty.
    fn synthetic_series(rows: usize) -> String {
        let mut s = String::from(
            "t [s],step [-],u_mean [m/s],drag_x [N/m],drag_y [N/m],momentum_residual [N/m]\n",
        );
        for k in 0..rows {
            let res = if k == 0 { String::new() } else { k.to_string() };
            s.push_str(&format!(
                "{:.9e},{},{},{k},,{res}\n",
                k as f64 * 1e-3 + 1e-7,
                10 * k,
                2 * k
            ));
        }
        s
    }

    fn cells(text: &str) -> Vec<Vec<String>> {
        text.lines()
            .skip(1)
            .map(|l| l.split(',').map(String::from).collect())
            .collect()
    }

    #[test]
    fn thinning_keeps_values_at_their_times_and_means_over_the_kept_interval() {
        let full = synthetic_series(26);
        let thin = thin(&full, 0.01).unwrap();
        assert_eq!(thin.lines().next(), full.lines().next(), "the header");
        let rows = cells(&thin);
        // Rows 0, 10, 20 and the last, 25.
        let steps: Vec<&str> = rows.iter().map(|r| r[1].as_str()).collect();
        assert_eq!(steps, ["0", "100", "200", "250"]);
        assert_eq!(
            thin.lines().nth(1),
            full.lines().nth(1),
            "the first row as written"
        );
        let u: Vec<&str> = rows.iter().map(|r| r[2].as_str()).collect();
        assert_eq!(
            u,
            ["0", "20", "40", "50"],
            "values at the row's time, copied"
        );
        // The means of rows 1-10, 11-20 and 21-25 (equal intervals).
        for (row, want) in rows[1..].iter().zip([5.5, 15.5, 23.0]) {
            for col in [3, 5] {
                let v: f64 = row[col].parse().unwrap();
                assert!((v - want).abs() < 1e-9, "column {col}: {v} against {want}");
            }
            assert_eq!(row[4], "", "an empty column stays empty");
        }
    }

    #[test]
    fn thinning_keeps_the_impulse_of_unevenly_spaced_rows() {
        let mut full = String::from("t [s],u_mean [m/s],drag_x [N/m],wall_force_x [N/m]\n");
        let (mut t, mut seed) = (0.0_f64, 7u64);
        for k in 0..1000 {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let r = (seed >> 11) as f64 / (1u64 << 53) as f64;
            if k > 0 {
                t += 1e-4 + 2e-3 * r;
            }
            let drag = 50.0 + 30.0 * (40.0 * t).sin() + r;
            full.push_str(&format!("{t:.9e},{},{drag:.9e},{:.9e}\n", t * 2.0, -drag));
        }
        let impulse = |text: &str, col: usize| -> f64 {
            let mut prev: Option<f64> = None;
            let mut sum = 0.0;
            for r in cells(text) {
                let t: f64 = r[0].parse().unwrap();
                if let Some(p) = prev {
                    sum += (t - p) * r[col].parse::<f64>().unwrap();
                }
                prev = Some(t);
            }
            sum
        };
        for every in [0.01, 0.037, 1.0] {
            let thin = thin(&full, every).unwrap();
            assert!(cells(&thin).len() < 1000 / 4, "every {every}: thinned");
            for col in [2, 3] {
                let (a, b) = (impulse(&full, col), impulse(&thin, col));
                assert!(
                    (a - b).abs() < 1e-9 * a.abs(),
                    "every {every}, column {col}: {a} against {b}"
                );
            }
            // The last row is kept.
            assert_eq!(
                cells(&thin).last().unwrap()[0],
                cells(&full).last().unwrap()[0]
            );
        }
    }

    #[test]
    fn thinning_refuses_what_is_not_a_series() {
        assert!(
            thin("t [s],drag_x [N/m]\n0,1\n", 0.0).is_err(),
            "no interval"
        );
        assert!(thin("", 0.01).is_err(), "empty");
        assert!(thin("u [m/s],drag_x [N/m]\n0,1\n", 0.01)
            .unwrap_err()
            .contains("first column"));
        assert!(thin("t [s],drag_x [N/m]\n0,1\n0,2\n", 0.01)
            .unwrap_err()
            .contains("increase"));
        assert!(thin("t [s],drag_x [N/m]\n0,1\n1,2,3\n", 0.01)
            .unwrap_err()
            .contains("cells"));
        assert!(thin("t [s],drag_x [N/m]\n0,1\n1,x\n", 0.01)
            .unwrap_err()
            .contains("drag_x"));
    }

    #[test]
    fn resume_refuses_a_file_with_other_columns() {
        let dir = std::env::temp_dir().join(format!("fibersph-series-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("fiber.csv");
        // This version's file continues.
        drop(FiberWriter::create(&path).unwrap());
        assert_eq!(FiberWriter::resume(&path, 0).unwrap().rows(), 0);
        // The earlier layout (without the fluid force) continues in its own columns.
        let earlier = "t [s],fiber [-],index [-],x [m],y [m],vx [m/s],vy [m/s],fx [N/m],fy [N/m]\n\
                       0.0,0,0,0.1,0.045,0,0,0,0\n";
        std::fs::write(&path, earlier).unwrap();
        let w = FiberWriter::resume(&path, 1).unwrap();
        assert!(!w.fluid && w.rows() == 1);
        // Any other layout does not.
        std::fs::write(&path, earlier.replace("fy [N/m]", "fy [N/m],extra [-]")).unwrap();
        let err = FiberWriter::resume(&path, 1).err().expect("refused");
        assert_eq!(err.kind(), std::io::ErrorKind::InvalidData);
        assert!(err.to_string().contains("not this version's"), "{err}");
        // And the file is left as it was.
        assert!(std::fs::read_to_string(&path).unwrap().ends_with("0,0,0\n"));
        assert!(ProfileWriter::resume(&path, 1).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
