//! Logging and progress on the terminal: log lines through `tracing` printed above the
//! progress bar when one is shown; a bar on a terminal, one line per output interval otherwise.

use fibersph::run::Progress;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::{Mutex, OnceLock};
use std::time::Instant;

/// The progress bar, when one is shown, so that log lines print above it.
static BAR: OnceLock<Mutex<Option<ProgressBar>>> = OnceLock::new();

struct LogWriter(Vec<u8>);

impl std::io::Write for LogWriter {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        self.0.extend_from_slice(b);
        Ok(b.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Drop for LogWriter {
    fn drop(&mut self) {
        let text = String::from_utf8_lossy(&self.0);
        let text = text.trim_end_matches('\n');
        let guard = BAR.get().and_then(|m| m.lock().ok());
        match guard.as_ref().and_then(|g| g.as_ref()) {
            Some(bar) if !bar.is_hidden() => bar.println(text),
            _ => eprintln!("{text}"),
        }
    }
}

pub fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_env("FIBERSPH_LOG")
        // The SVG renderer of the PNG figures logs every glyph it cannot place: errors only.
        .unwrap_or_else(|_| {
            tracing_subscriber::EnvFilter::new("info,usvg=error,resvg=error,tiny_skia=error")
        });
    tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_target(false)
        .with_ansi(std::io::stderr().is_terminal())
        .with_writer(|| LogWriter(Vec::new()))
        .init();
}

fn new_bar() -> ProgressBar {
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(1000), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30.cyan/blue} {percent:>3}% {msg} ETA {eta}")
            .expect("valid template"),
    );
    *BAR.get_or_init(|| Mutex::new(None))
        .lock()
        .expect("bar lock") = Some(bar.clone());
    bar
}

/// The wall time left, from the simulated time `done` [s] that took `elapsed` [s] of wall time
/// and the simulated time `left` [s] (as if the rate held): "left ~1h05m".
pub fn remaining(elapsed: f64, done: f64, left: f64) -> String {
    if !(done > 0.0 && elapsed > 1.0 && left > 0.0) {
        return String::new();
    }
    let s = (elapsed * left / done).round() as u64;
    if s >= 3600 {
        format!("left ~{}h{:02}m", s / 3600, s % 3600 / 60)
    } else {
        format!("left ~{}m{:02}s", s / 60, s % 60)
    }
}

/// Progress reporting: a bar on a terminal, otherwise one log line per output interval.
pub struct Reporter {
    bar: ProgressBar,
    start: Instant,
    last_draw: Instant,
    /// Step and time of the first report (a resumed run starts mid-way).
    first: Option<(u64, f64)>,
    /// Prefix of the log lines (cases running side by side log, with their names).
    label: String,
}

impl Reporter {
    pub fn new() -> Self {
        Self {
            bar: new_bar(),
            start: Instant::now(),
            last_draw: Instant::now(),
            first: None,
            label: String::new(),
        }
    }

    /// Log lines only, each starting with `name`.
    pub fn labelled(name: &str) -> Self {
        Self {
            bar: ProgressBar::hidden(),
            start: Instant::now(),
            last_draw: Instant::now(),
            first: None,
            label: format!("{name}: "),
        }
    }

    pub fn update(&mut self, p: &Progress) {
        let (step0, t0) = *self.first.get_or_insert_with(|| {
            self.start = Instant::now();
            (p.step, p.t)
        });
        let elapsed = self.start.elapsed().as_secs_f64();
        let sps = p.step.saturating_sub(step0) as f64 / elapsed.max(1e-9);
        if self.bar.is_hidden() {
            if let Some(s) = &p.sample {
                tracing::info!(
                    "{}t = {:.5} s  step {}  dt = {:.3e} s ({})  u_mean = {:.4e} m/s  {:.0} steps/s  {}",
                    self.label,
                    s.t,
                    p.step,
                    p.dt,
                    p.dt_limit.name(),
                    s.u_mean,
                    sps,
                    remaining(elapsed, p.t - t0, p.t_end - p.t)
                );
            }
            return;
        }
        if self.last_draw.elapsed().as_millis() < 100 {
            return;
        }
        self.last_draw = Instant::now();
        self.bar
            .set_position(((p.t / p.t_end) * 1000.0).clamp(0.0, 1000.0) as u64);
        self.bar.set_message(format!(
            "t = {:.5}/{} s  dt = {:.2e} s ({})  {:.0} steps/s",
            p.t,
            p.t_end,
            p.dt,
            p.dt_limit.name(),
            sps
        ));
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Drop for Reporter {
    fn drop(&mut self) {
        self.finish();
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn remaining_time_is_the_rate_so_far_carried_to_the_end() {
        // 0.1 s simulated in 60 s of wall time, 0.5 s to go: 300 s.
        assert_eq!(super::remaining(60.0, 0.1, 0.5), "left ~5m00s");
        assert_eq!(super::remaining(3600.0, 0.5, 0.6), "left ~1h12m");
        // Nothing to say before any progress, in the first second, or at the end.
        assert_eq!(super::remaining(60.0, 0.0, 0.5), "");
        assert_eq!(super::remaining(0.5, 0.1, 0.5), "");
        assert_eq!(super::remaining(60.0, 0.1, 0.0), "");
    }
}
