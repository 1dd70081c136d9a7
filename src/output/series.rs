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

#[cfg(test)]
mod tests {
    use super::*;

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
