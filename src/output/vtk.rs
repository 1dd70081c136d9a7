//! Hand-written VTK XML writer: PolyData `.vtp` files (points as vertices, 3-component vectors
//! with z = 0, base64 binary arrays) and the `.pvd` collection that gives ParaView the times.

use super::write_atomic;
use crate::particles::{Kind, Particles};
use base64::Engine;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One data array of a `.vtp` file.
enum Array<'a> {
    F64 {
        name: &'a str,
        comps: usize,
        data: Vec<f64>,
    },
    U32 {
        name: &'a str,
        data: Vec<u32>,
    },
    U8 {
        name: &'a str,
        data: Vec<u8>,
    },
}

/// Points and Float64 point arrays of a `.vtp` written by this module (inline base64 binary
/// with a UInt64 header), by name; "Points" holds x, y, z per point.
#[derive(Debug, Clone, Default)]
pub struct VtpData {
    pub arrays: std::collections::HashMap<String, (usize, Vec<f64>)>,
}

impl VtpData {
    /// The array `name` with `comps` components per point, if present.
    pub fn get(&self, name: &str) -> Option<(usize, &[f64])> {
        self.arrays.get(name).map(|(c, v)| (*c, v.as_slice()))
    }
}

/// The value of attribute `key` in an XML tag's text (`key="value"`), if present.
pub fn xml_attr<'a>(tag: &'a str, key: &str) -> Option<&'a str> {
    tag.split(&format!("{key}=\"")).nth(1)?.split('"').next()
}

/// Reads the Float64 arrays of a `.vtp` file written by [`VtkSeries`] (not a general VTK
/// reader).
pub fn read_vtp(path: &Path) -> Result<VtpData, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let bad = |what: &str| format!("{}: {what}", path.display());
    let mut out = VtpData::default();
    let mut rest = text.as_str();
    while let Some(start) = rest.find("<DataArray ") {
        rest = &rest[start..];
        let head_end = rest
            .find('>')
            .ok_or_else(|| bad("unterminated DataArray"))?;
        let head = &rest[..head_end];
        let body_end = rest
            .find("</DataArray>")
            .ok_or_else(|| bad("unterminated DataArray"))?;
        let body = rest[head_end + 1..body_end].trim();
        let attr = |key: &str| xml_attr(head, key);
        if attr("type") == Some("Float64") {
            let name = attr("Name").ok_or_else(|| bad("DataArray without Name"))?;
            let comps: usize = attr("NumberOfComponents")
                .and_then(|c| c.parse().ok())
                .unwrap_or(1);
            let bytes = base64::engine::general_purpose::STANDARD
                .decode(body)
                .map_err(|e| bad(&format!("array {name}: {e}")))?;
            if bytes.len() < 8 {
                return Err(bad(&format!("array {name}: no header")));
            }
            let n = u64::from_le_bytes(bytes[..8].try_into().expect("8 bytes")) as usize;
            if bytes.len() < 8 + n || !n.is_multiple_of(8) {
                return Err(bad(&format!("array {name}: truncated")));
            }
            let values = bytes[8..8 + n]
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
                .collect();
            out.arrays.insert(name.to_string(), (comps, values));
        }
        rest = &rest[body_end + "</DataArray>".len()..];
    }
    Ok(out)
}

fn encode(bytes: &[u8]) -> String {
    let mut buf = Vec::with_capacity(bytes.len() + 8);
    buf.extend_from_slice(&(bytes.len() as u64).to_le_bytes());
    buf.extend_from_slice(bytes);
    base64::engine::general_purpose::STANDARD.encode(buf)
}

fn f64_bytes(v: &[f64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn data_array(out: &mut String, a: &Array) {
    let (ty, name, comps, payload) = match a {
        Array::F64 { name, comps, data } => ("Float64", *name, *comps, encode(&f64_bytes(data))),
        Array::U32 { name, data } => (
            "UInt32",
            *name,
            1,
            encode(
                &data
                    .iter()
                    .flat_map(|x| x.to_le_bytes())
                    .collect::<Vec<_>>(),
            ),
        ),
        Array::U8 { name, data } => ("UInt8", *name, 1, encode(data)),
    };
    let _ = writeln!(
        out,
        "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"binary\">{payload}</DataArray>"
    );
}

/// The text of a `.vtp` with `n` points at `xy` (z = 0) and point data `arrays`: vertices,
/// or, with `lines` = the point counts of consecutive polylines, polylines.
fn polydata(xy: &[(f64, f64)], arrays: &[Array], lines: Option<&[usize]>) -> String {
    let n = xy.len();
    let mut s = String::with_capacity(64 * n + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<PolyData>\n");
    let (verts, nlines) = match lines {
        Some(l) => (0, l.len()),
        None => (n, 0),
    };
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{verts}\" NumberOfLines=\"{nlines}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("<PointData>\n");
    for a in arrays {
        data_array(&mut s, a);
    }
    s.push_str("</PointData>\n<Points>\n");
    let pts: Vec<f64> = xy.iter().flat_map(|&(x, y)| [x, y, 0.0]).collect();
    data_array(
        &mut s,
        &Array::F64 {
            name: "Points",
            comps: 3,
            data: pts,
        },
    );
    s.push_str("</Points>\n");
    let conn: Vec<u32> = (0..n as u32).collect();
    let cell = |s: &mut String, tag: &str, offsets: Vec<u32>| {
        let _ = writeln!(s, "<{tag}>");
        data_array(
            s,
            &Array::U32 {
                name: "connectivity",
                data: conn.clone(),
            },
        );
        data_array(
            s,
            &Array::U32 {
                name: "offsets",
                data: offsets,
            },
        );
        let _ = writeln!(s, "</{tag}>");
    };
    match lines {
        Some(l) => cell(
            &mut s,
            "Lines",
            l.iter()
                .scan(0u32, |end, &len| {
                    *end += len as u32;
                    Some(*end)
                })
                .collect(),
        ),
        None => cell(&mut s, "Verts", (1..=n as u32).collect()),
    }
    s.push_str("</Piece>\n</PolyData>\n</VTKFile>\n");
    s
}

/// Particle indices of one kind, in creation order (stable across the cell sort).
fn indices_by_id(p: &Particles, kind: Kind) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..p.len()).filter(|&i| p.kind[i] == kind).collect();
    idx.sort_unstable_by_key(|&i| p.id[i]);
    idx
}

/// The `.vtp` text of the particles of `kind`.
pub fn particles_vtp(p: &Particles, kind: Kind) -> String {
    subset_vtp(p, indices_by_id(p, kind), &[])
}

/// The `.vtp` text of the particles of `kind` with further per-particle scalars (`values` in
/// storage order, one entry per particle), e.g. the vorticity.
pub fn particles_vtp_with(p: &Particles, kind: Kind, extra: &[(&str, &[f64])]) -> String {
    subset_vtp(p, indices_by_id(p, kind), extra)
}

/// The `.vtp` text of the particles of every kind within `radius` [m] of `(x, y)` (minimum
/// image in x with period `length`): the neighbourhood of a particle where a guard fired.
pub fn neighbourhood_vtp(p: &Particles, x: f64, y: f64, radius: f64, length: f64) -> String {
    let mut idx: Vec<usize> = (0..p.len())
        .filter(|&i| {
            let dx = crate::neighbors::min_image(p.x[i] - x, length);
            let dy = p.y[i] - y;
            // NaN positions are kept: they are what one wants to see.
            let r2 = dx * dx + dy * dy;
            r2 <= radius * radius || r2.is_nan()
        })
        .collect();
    idx.sort_unstable_by_key(|&i| p.id[i]);
    subset_vtp(p, idx, &[])
}

fn subset_vtp(p: &Particles, idx: Vec<usize>, extra: &[(&str, &[f64])]) -> String {
    let xy: Vec<(f64, f64)> = idx.iter().map(|&i| (p.x[i], p.y[i])).collect();
    let arrays = [
        Array::F64 {
            name: "velocity",
            comps: 3,
            data: idx.iter().flat_map(|&i| [p.vx[i], p.vy[i], 0.0]).collect(),
        },
        Array::F64 {
            name: "density",
            comps: 1,
            data: idx.iter().map(|&i| p.rho[i]).collect(),
        },
        Array::F64 {
            name: "pressure",
            comps: 1,
            data: idx.iter().map(|&i| p.p[i]).collect(),
        },
        Array::F64 {
            name: "acceleration",
            comps: 3,
            data: idx.iter().flat_map(|&i| [p.ax[i], p.ay[i], 0.0]).collect(),
        },
        Array::U32 {
            name: "id",
            data: idx.iter().map(|&i| p.id[i]).collect(),
        },
        Array::U8 {
            name: "kind",
            data: idx.iter().map(|&i| p.kind[i] as u8).collect(),
        },
    ];
    let mut arrays = Vec::from(arrays);
    for (name, values) in extra {
        arrays.push(Array::F64 {
            name,
            comps: 1,
            data: idx.iter().map(|&i| values[i]).collect(),
        });
    }
    polydata(&xy, &arrays, None)
}

/// The `.vtp` text of all fibers as polylines, in chain order (positions wrapped into the
/// period, so a fiber across the seam shows as one line reaching past it), with velocity,
/// force (tension + bending + external), the fluid's force F^D, the particle's density and
/// pressure (Eqs. 9 and 11: they enter the fluid's Eq. 12 as a fluid particle's do) and the
/// fiber and particle index.
pub fn fibers_vtp(fibers: &crate::fiber::chains::Fibers, p: &Particles) -> String {
    let mut xy = Vec::new();
    let (mut vel, mut force, mut fib, mut index) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut fluid, mut rho, mut pressure) = (Vec::new(), Vec::new(), Vec::new());
    let mut lens = Vec::new();
    for (c, ch) in fibers.chains.iter().enumerate() {
        let (x, y) = fibers.positions(c, p);
        lens.push(x.len());
        for k in 0..x.len() {
            let i = fibers.index(c, k);
            xy.push((x[k], y[k]));
            vel.extend([p.vx[i], p.vy[i], 0.0]);
            force.extend([ch.force[k][0], ch.force[k][1], 0.0]);
            fluid.extend([ch.fluid[k][0], ch.fluid[k][1], 0.0]);
            rho.push(p.rho[i]);
            pressure.push(p.p[i]);
            fib.push(c as u32);
            index.push(k as u32);
        }
    }
    let arrays = [
        Array::F64 {
            name: "velocity",
            comps: 3,
            data: vel,
        },
        Array::F64 {
            name: "force",
            comps: 3,
            data: force,
        },
        Array::F64 {
            name: "fluid_force",
            comps: 3,
            data: fluid,
        },
        Array::F64 {
            name: "density",
            comps: 1,
            data: rho,
        },
        Array::F64 {
            name: "pressure",
            comps: 1,
            data: pressure,
        },
        Array::U32 {
            name: "fiber",
            data: fib,
        },
        Array::U32 {
            name: "index",
            data: index,
        },
    ];
    polydata(&xy, &arrays, Some(&lens))
}

/// A series of snapshots of one kind of particle: `NAME_NNNNNN.vtp` files and `NAME.pvd`.
pub struct VtkSeries {
    dir: PathBuf,
    name: String,
    entries: Vec<(f64, String)>,
}

impl VtkSeries {
    /// A series in `dir` (created if missing).
    pub fn new(dir: &Path, name: &str) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            name: name.to_string(),
            entries: Vec::new(),
        })
    }

    /// A series continuing with the snapshots `entries` (time, file) already written.
    pub fn resume(dir: &Path, name: &str, entries: Vec<(f64, String)>) -> std::io::Result<Self> {
        let mut s = Self::new(dir, name)?;
        s.entries = entries;
        Ok(s)
    }

    /// The snapshots written: (time [s], file name).
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Number of snapshots written.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True before the first snapshot.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Writes the next snapshot (time `t` [s]) and rewrites the `.pvd`, both atomically.
    pub fn write(&mut self, t: f64, vtp: &str) -> std::io::Result<PathBuf> {
        let file = format!("{}_{:06}.vtp", self.name, self.entries.len());
        let path = self.dir.join(&file);
        write_atomic(&path, vtp.as_bytes())?;
        self.entries.push((t, file));
        let mut pvd = String::from("<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n<Collection>\n");
        for (t, f) in &self.entries {
            let _ = writeln!(
                pvd,
                "<DataSet timestep=\"{t:.9e}\" group=\"\" part=\"0\" file=\"{f}\"/>"
            );
        }
        pvd.push_str("</Collection>\n</VTKFile>\n");
        write_atomic(&self.dir.join(format!("{}.pvd", self.name)), pvd.as_bytes())?;
        Ok(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vtp_is_well_formed_and_decodes() {
        let mut p = Particles::default();
        p.push(Kind::Fluid, 0.1, 0.2, 1e-3, 1000.0, 1.0);
        p.push(Kind::Wall, 0.3, -0.1, 1e-3, 1000.0, 1.0);
        p.push(Kind::Fluid, 0.5, 0.6, 1e-3, 1000.0, 1.0);
        let s = particles_vtp(&p, Kind::Fluid);
        assert!(s.contains("NumberOfPoints=\"2\""));
        assert_eq!(
            s.matches("<DataArray").count(),
            s.matches("</DataArray>").count()
        );
        // Points decode back to (0.1, 0.2, 0), (0.5, 0.6, 0).
        let start = s.find("Name=\"Points\"").unwrap();
        let body = &s[start..];
        let b64 = &body[body.find('>').unwrap() + 1..body.find("</DataArray>").unwrap()];
        let raw = base64::engine::general_purpose::STANDARD
            .decode(b64)
            .unwrap();
        assert_eq!(u64::from_le_bytes(raw[..8].try_into().unwrap()), 48);
        let v: Vec<f64> = raw[8..]
            .chunks(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(v, vec![0.1, 0.2, 0.0, 0.5, 0.6, 0.0]);
    }

    #[test]
    fn extra_arrays_are_written_and_read_back() {
        let mut p = Particles::default();
        for i in 0..5 {
            p.push(Kind::Fluid, 0.1 * i as f64, 0.2, 1.0, 1000.0, 1.0);
        }
        let w: Vec<f64> = (0..5).map(|i| i as f64 * 1.5 - 2.0).collect();
        let text = particles_vtp_with(&p, Kind::Fluid, &[("vorticity", &w)]);
        let dir = std::env::temp_dir().join(format!("fibersph-vtp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.vtp");
        std::fs::write(&path, text).unwrap();
        let d = read_vtp(&path).unwrap();
        assert_eq!(d.get("vorticity").unwrap(), (1, w.as_slice()));
        let (c, pts) = d.get("Points").unwrap();
        assert_eq!((c, pts.len(), pts[3]), (3, 15, 0.1));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn fibers_are_polylines() {
        let case =
            crate::case::parse(crate::case::builtin("vibration").unwrap(), "v", &[]).unwrap();
        let sim = crate::sim::Simulation::new(&case);
        let s = fibers_vtp(sim.fibers(), &sim.particles);
        assert!(s.contains("NumberOfPoints=\"51\"") && s.contains("NumberOfLines=\"1\""));
        assert!(s.contains("<Lines>") && !s.contains("<Verts>"));
    }
}
