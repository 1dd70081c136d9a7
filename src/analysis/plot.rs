//! Figures as SVG (plotters), each written with the CSV of the points it shows.

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::Path;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Style {
    Line,
    Points,
    /// Small points, for particle fields.
    Dots,
    /// Large outlined markers, for a few points each of which matters (a sweep's cases).
    Markers,
    /// A line through large markers.
    LineMarkers,
    /// Filled squares of the given side [in x units] centred on the points (binned fields).
    Cells(f64),
    /// Separate line segments: points 0–1, 2–3, … (arrows).
    Segments,
    Dashed,
}

/// One named series of (x, y) points.
#[derive(Debug, Clone)]
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub style: Style,
    /// A fixed colour (RGB); by default the palette's colour for the series' position.
    pub color: Option<(u8, u8, u8)>,
}

impl Series {
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self {
            name: name.into(),
            points: points
                .into_iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .collect(),
            style,
            color: None,
        }
    }

    /// The series drawn in colour `rgb`.
    pub fn colored(mut self, rgb: (u8, u8, u8)) -> Self {
        self.color = Some(rgb);
        self
    }
}

/// A blue–white–red colour for `v` in [−1, 1] (clamped): negative blue, positive red.
pub fn diverging(v: f64) -> (u8, u8, u8) {
    let v = v.clamp(-1.0, 1.0);
    let mix = |a: f64, b: f64, t: f64| (a + (b - a) * t).round() as u8;
    if v < 0.0 {
        let t = -v;
        (
            mix(255.0, 33.0, t),
            mix(255.0, 102.0, t),
            mix(255.0, 172.0, t),
        )
    } else {
        (
            mix(255.0, 178.0, v),
            mix(255.0, 24.0, v),
            mix(255.0, 43.0, v),
        )
    }
}

/// A figure: axes labels with units, optional log axes, series with a legend.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
    /// Equal scales on both axes (for shapes in the plane).
    pub equal_axes: bool,
    /// Fixed plotted ranges (x, y) instead of the data's.
    pub limits: Option<((f64, f64), (f64, f64))>,
    /// The legend in the upper right corner instead of the upper left.
    pub legend_upper_right: bool,
}

impl Figure {
    pub fn new(title: &str, x_label: &str, y_label: &str) -> Self {
        Self {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            series: Vec::new(),
            equal_axes: false,
            limits: None,
            legend_upper_right: false,
        }
    }

    pub fn log_log(mut self) -> Self {
        self.log_x = true;
        self.log_y = true;
        self
    }

    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// The plotted range of x and y (positive values only on log axes), padded by 5 %.
    fn ranges(&self) -> Option<((f64, f64), (f64, f64))> {
        if self.limits.is_some() {
            return self.limits;
        }
        let pts = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| (!self.log_x || p.0 > 0.0) && (!self.log_y || p.1 > 0.0));
        let (mut x0, mut x1, mut y0, mut y1) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for p in pts {
            x0 = x0.min(p.0);
            x1 = x1.max(p.0);
            y0 = y0.min(p.1);
            y1 = y1.max(p.1);
        }
        if !(x0.is_finite() && y0.is_finite()) {
            return None;
        }
        let pad = |a: f64, b: f64, log: bool| {
            if log {
                let (la, lb) = (a.ln(), b.ln());
                let d = ((lb - la) * 0.05).max(0.05);
                ((la - d).exp(), (lb + d).exp())
            } else {
                let d = ((b - a) * 0.05).max(a.abs().max(b.abs()) * 0.05).max(1e-12);
                (a - d, b + d)
            }
        };
        let (mut xr, mut yr) = (pad(x0, x1, self.log_x), pad(y0, y1, self.log_y));
        if self.equal_axes {
            let (wx, wy) = (xr.1 - xr.0, yr.1 - yr.0);
            let w = wx.max(wy / 0.7);
            let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
            xr = (cx - 0.5 * w, cx + 0.5 * w);
            yr = (cy - 0.35 * w, cy + 0.35 * w);
        }
        Some((xr, yr))
    }

    /// Writes `<stem>.svg`, `<stem>.png` (where the system has fonts) and `<stem>.csv`
    /// (columns: series, x, y with the axis labels as header) into `dir`.
    pub fn write(&self, dir: &Path, stem: &str) -> Result<(), String> {
        let mut csv = format!("series,{},{}\n", self.x_label, self.y_label);
        for s in &self.series {
            for p in &s.points {
                csv.push_str(&format!("{},{:.9e},{:.9e}\n", s.name, p.0, p.1));
            }
        }
        let csv_path = dir.join(format!("{stem}.csv"));
        crate::output::write_atomic(&csv_path, csv.as_bytes())
            .map_err(|e| format!("{}: {e}", csv_path.display()))?;
        let svg_path = dir.join(format!("{stem}.svg"));
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (860, 600)).into_drawing_area();
            root.fill(&WHITE).map_err(|e| e.to_string())?;
            match self.ranges() {
                None => {
                    root.draw(&Text::new(
                        format!("{}: no data", self.title),
                        (40, 280),
                        ("sans-serif", 22),
                    ))
                    .map_err(|e| e.to_string())?;
                }
                Some(((x0, x1), (y0, y1))) => match (self.log_x, self.log_y) {
                    (false, false) => self.draw(&root, x0..x1, y0..y1)?,
                    (true, true) => self.draw(
                        &root,
                        (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                        (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
                    )?,
                    (true, false) => self.draw(
                        &root,
                        (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                        y0..y1,
                    )?,
                    (false, true) => self.draw(
                        &root,
                        x0..x1,
                        (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
                    )?,
                },
            }
            root.present().map_err(|e| e.to_string())?;
        }
        crate::output::write_atomic(&svg_path, svg.as_bytes())
            .map_err(|e| format!("{}: {e}", svg_path.display()))?;
        let png_path = dir.join(format!("{stem}.png"));
        match svg_to_png(&svg).map_err(|e| format!("{}: {e}", png_path.display()))? {
            Some(png) => crate::output::write_atomic(&png_path, &png)
                .map_err(|e| format!("{}: {e}", png_path.display())),
            None => Ok(()),
        }
    }

    fn draw<X, Y>(
        &self,
        root: &DrawingArea<SVGBackend, plotters::coord::Shift>,
        xr: X,
        yr: Y,
    ) -> Result<(), String>
    where
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let e = |e: DrawingAreaErrorKind<_>| e.to_string();
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 24))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(xr, yr)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_labels(10)
            .y_labels(10)
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 18))
            .draw()
            .map_err(e)?;
        for (k, s) in self.series.iter().enumerate() {
            let color = match s.color {
                Some((r, g, b)) => RGBColor(r, g, b).to_rgba(),
                None => Palette99::pick(k).to_rgba(),
            };
            let pts = s.points.iter().copied();
            let anno = match s.style {
                Style::Line => chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                    .map_err(e)?,
                Style::Dashed => chart
                    .draw_series(DashedLineSeries::new(pts, 8, 5, color.stroke_width(2)))
                    .map_err(e)?,
                Style::Points => chart
                    .draw_series(pts.map(|p| Circle::new(p, 2, color.filled())))
                    .map_err(e)?,
                Style::Markers | Style::LineMarkers => {
                    if s.style == Style::LineMarkers {
                        chart
                            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
                            .map_err(e)?;
                    }
                    chart
                        .draw_series(pts.clone().map(|p| Circle::new(p, 6, color.filled())))
                        .map_err(e)?;
                    chart
                        .draw_series(pts.map(|p| Circle::new(p, 6, BLACK.stroke_width(1))))
                        .map_err(e)?
                }
                Style::Dots => chart
                    .draw_series(pts.map(|p| Circle::new(p, 1, color.filled())))
                    .map_err(e)?,
                Style::Segments => chart
                    .draw_series(
                        s.points
                            .chunks_exact(2)
                            .map(|c| PathElement::new(vec![c[0], c[1]], color.stroke_width(1))),
                    )
                    .map_err(e)?,
                Style::Cells(side) => chart
                    .draw_series(pts.map(|p| {
                        let h = 0.5 * side;
                        Rectangle::new([(p.0 - h, p.1 - h), (p.0 + h, p.1 + h)], color.filled())
                    }))
                    .map_err(e)?,
            };
            anno.label(s.name.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
        }
        chart
            .configure_series_labels()
            .position(if self.legend_upper_right {
                SeriesLabelPosition::UpperRight
            } else {
                SeriesLabelPosition::UpperLeft
            })
            .label_font(("sans-serif", 16))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(e)?;
        Ok(())
    }
}

/// The system fonts for the PNG figures, with a sans-serif family chosen (None if the system
/// has no fonts: the PNGs are then not written, the SVGs are complete anyway).
fn fonts() -> Option<std::sync::Arc<resvg::usvg::fontdb::Database>> {
    use std::sync::{Arc, OnceLock};
    static FONTS: OnceLock<Option<Arc<resvg::usvg::fontdb::Database>>> = OnceLock::new();
    FONTS
        .get_or_init(|| {
            let mut db = resvg::usvg::fontdb::Database::new();
            db.load_system_fonts();
            let families: Vec<String> = db
                .faces()
                .flat_map(|f| f.families.iter().map(|(name, _)| name.clone()))
                .collect();
            let sans = ["DejaVu Sans", "Liberation Sans", "Arial", "Helvetica"]
                .iter()
                .map(|s| s.to_string())
                .find(|want| families.contains(want))
                .or_else(|| families.iter().find(|f| f.contains("Sans")).cloned())
                .or_else(|| families.first().cloned());
            match sans {
                Some(name) => {
                    db.set_sans_serif_family(name);
                    Some(Arc::new(db))
                }
                None => {
                    tracing::warn!("no system fonts found: figures are written as SVG only");
                    None
                }
            }
        })
        .clone()
}

/// The PNG (at 1.5× the SVG's size) of an SVG figure, text set in the system's sans-serif
/// font; None if the system has no fonts.
pub fn svg_to_png(svg: &str) -> Result<Option<Vec<u8>>, String> {
    use resvg::{tiny_skia, usvg};
    let Some(fonts) = fonts() else {
        return Ok(None);
    };
    let opt = usvg::Options {
        fontdb: fonts,
        ..Default::default()
    };
    let tree = usvg::Tree::from_str(svg, &opt).map_err(|e| e.to_string())?;
    let scale = 1.5;
    let size = tree
        .size()
        .to_int_size()
        .scale_by(scale)
        .ok_or("empty figure")?;
    let mut pixmap =
        tiny_skia::Pixmap::new(size.width(), size.height()).ok_or("figure too large")?;
    pixmap.fill(tiny_skia::Color::WHITE);
    resvg::render(
        &tree,
        tiny_skia::Transform::from_scale(scale, scale),
        &mut pixmap.as_mut(),
    );
    // The background is opaque white, so the pixels are opaque and their premultiplied RGB
    // is the colour: written as 8-bit RGB, deflated at the default level (tiny-skia's own
    // encoder takes the fast one, which leaves a line plot 5-10 times larger).
    let rgb: Vec<u8> = pixmap
        .data()
        .chunks_exact(4)
        .flat_map(|px| [px[0], px[1], px[2]])
        .collect();
    let mut png_bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut png_bytes, size.width(), size.height());
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Default);
    encoder.set_filter(png::FilterType::Sub);
    let mut writer = encoder.write_header().map_err(|e| e.to_string())?;
    writer.write_image_data(&rgb).map_err(|e| e.to_string())?;
    writer.finish().map_err(|e| e.to_string())?;
    Ok(Some(png_bytes))
}

/// Ticks of a log axis over [a, b] (a > 0): 1, 2, 3, 5 and 7 times the powers of ten inside,
/// thinned to at most about a dozen.
fn log_ticks(a: f64, b: f64) -> Vec<f64> {
    let within = |mantissas: &[f64]| -> Vec<f64> {
        let mut out = Vec::new();
        for k in a.log10().floor() as i32..=b.log10().ceil() as i32 {
            for m in mantissas {
                let v = m * 10f64.powi(k);
                if v >= a && v <= b {
                    out.push(v);
                }
            }
        }
        out
    };
    let all = within(&[1.0, 2.0, 3.0, 5.0, 7.0]);
    if all.len() <= 12 {
        return all;
    }
    let some = within(&[1.0, 3.0]);
    if some.len() <= 12 {
        some
    } else {
        within(&[1.0])
    }
}

/// A tick label: plain decimals for moderate values, otherwise scientific.
fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{v:.digits$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        s
    } else {
        format!("{v:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_svg_and_csv_with_labels() {
        let dir = std::env::temp_dir().join(format!("fibersph-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = Figure::new("drag", "u_mean [m/s]", "drag_x [N/m]")
            .log_log()
            .with(Series::new(
                "data",
                (1..50)
                    .map(|i| (i as f64 * 0.1, (i as f64).powi(2)))
                    .collect(),
                Style::Points,
            ))
            .with(Series::new(
                "fit",
                vec![(0.1, 1.0), (4.9, 2401.0)],
                Style::Dashed,
            ));
        f.write(&dir, "drag").unwrap();
        let svg = std::fs::read_to_string(dir.join("drag.svg")).unwrap();
        assert!(svg.contains("u_mean [m/s]") && svg.contains("drag_x [N/m]"));
        assert!(
            svg.contains("\nfit\n") && svg.contains("\ndata\n"),
            "legend entries"
        );
        // PNG where the system has fonts (the project's machines do).
        if super::fonts().is_some() {
            let png = std::fs::read(dir.join("drag.png")).unwrap();
            assert_eq!(&png[1..4], b"PNG");
            let mut reader = png::Decoder::new(std::io::Cursor::new(&png))
                .read_info()
                .unwrap();
            let mut px = vec![0; reader.output_buffer_size()];
            let info = reader.next_frame(&mut px).unwrap();
            assert_eq!(
                (info.color_type, info.bit_depth),
                (png::ColorType::Rgb, png::BitDepth::Eight)
            );
            assert_eq!(
                (info.width, info.height),
                (1290, 900),
                "1.5 x the SVG's 860 x 600"
            );
            assert_eq!(&px[..3], &[255, 255, 255], "white background");
            let dark = px
                .chunks_exact(3)
                .filter(|p| p.iter().all(|&c| c < 128))
                .count();
            assert!(
                dark > 1000,
                "axes, text and points drawn: {dark} dark pixels"
            );
            // 47 kB; tiny-skia's own encoder (fast deflate, RGBA) wrote this figure in 181 kB.
            assert!(png.len() < 100_000, "{} bytes", png.len());
        }
        let csv = std::fs::read_to_string(dir.join("drag.csv")).unwrap();
        assert!(csv.starts_with("series,u_mean [m/s],drag_x [N/m]\n"));
        assert_eq!(csv.lines().count(), 1 + 49 + 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
