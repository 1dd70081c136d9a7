//! Bending modes of a fiber held at its midpoint (the paper's Sec. III A, Figs. 6–7), from the
//! end-point track of `series.csv`, and the vortex-shedding onset from the lift.
//!
//! Per sample, with the fiber length L and the midpoint (x_c, y_c):
//!
//! * `closed`: the two ends within `closed_gap`·L of each other;
//! * `flapping`: an end point's y oscillates (the paper's Fig. 7 plots the two ends' y): over a
//!   window of `window` s around the sample the peak-to-peak of end1_y or of end2_y, less its
//!   trend, exceeds `flap_amplitude`·L. Either end counts, so the ends swinging together (the
//!   whole fiber swaying across the flow) flap as well as the ends swinging against each other;
//! * `u-shape`: both ends downstream of the midpoint by more than `bent`·L and the shape
//!   symmetric: |(end1_y − y_c) + (end2_y − y_c)| < `symmetry`·L;
//! * `straight`: both ends within `bent`·L of the midpoint's x (little deflection);
//! * `other`: none of these (e.g. an asymmetric transient).
//!
//! A mode change counts once the new mode has lasted `min_duration` s (shorter excursions
//! are absorbed into the mode before them).

use serde::Serialize;

/// Thresholds of the classification (fractions of the fiber length, times in s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeCriteria {
    pub closed_gap: f64,
    pub flap_amplitude: f64,
    pub bent: f64,
    pub symmetry: f64,
    pub window: f64,
    pub min_duration: f64,
}

impl Default for ModeCriteria {
    fn default() -> Self {
        Self {
            closed_gap: 0.1,
            flap_amplitude: 0.2,
            bent: 0.05,
            symmetry: 0.1,
            window: 0.1,
            min_duration: 0.05,
        }
    }
}

/// A bending mode (written as its [`Mode::name`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Straight,
    UShape,
    Flapping,
    Closed,
    Other,
}

impl Mode {
    /// The name in `summary.json`, tables and legends.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Straight => "straight",
            Mode::UShape => "u-shape",
            Mode::Flapping => "flapping",
            Mode::Closed => "closed",
            Mode::Other => "other",
        }
    }
}

impl Serialize for Mode {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// One sample of the end-point track.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndSample {
    pub t: f64,
    pub u: f64,
    pub end1: (f64, f64),
    pub end2: (f64, f64),
}

/// A stretch of the run in one mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModeSpan {
    pub mode: Mode,
    /// Start time [s] and mean flow velocity then [m/s].
    pub t_start: f64,
    pub u_start: f64,
    /// For flapping: dominant frequency [Hz] and end-point y amplitude (half peak-to-peak) [m]
    /// over the span.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frequency_hz: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub amplitude: Option<f64>,
}

/// The mode of every sample (before the minimum-duration filter).
pub fn classify(s: &[EndSample], length: f64, center: (f64, f64), c: &ModeCriteria) -> Vec<Mode> {
    let swing = swing(s, c.window);
    (0..s.len())
        .map(|i| {
            let q = &s[i];
            let gap = ((q.end1.0 - q.end2.0).powi(2) + (q.end1.1 - q.end2.1).powi(2)).sqrt();
            if gap < c.closed_gap * length {
                return Mode::Closed;
            }
            if swing[i] > c.flap_amplitude * length {
                return Mode::Flapping;
            }
            let down1 = q.end1.0 - center.0;
            let down2 = q.end2.0 - center.0;
            if down1.abs() < c.bent * length && down2.abs() < c.bent * length {
                return Mode::Straight;
            }
            let asym = ((q.end1.1 - center.1) + (q.end2.1 - center.1)).abs();
            if down1 > c.bent * length && down2 > c.bent * length && asym < c.symmetry * length {
                return Mode::UShape;
            }
            Mode::Other
        })
        .collect()
}

/// The swing of the ends at every sample [m]: over a window of `window` s around it, the
/// peak-to-peak of end1_y and of end2_y, each less its least-squares line, the larger of the
/// two (what `flapping` compares with `flap_amplitude`·L).
pub fn swing(s: &[EndSample], window: f64) -> Vec<f64> {
    let n = s.len();
    let y1: Vec<f64> = s.iter().map(|q| q.end1.1).collect();
    let y2: Vec<f64> = s.iter().map(|q| q.end2.1).collect();
    let (mut lo, mut hi) = (0, 0);
    (0..n)
        .map(|i| {
            while lo < n && s[lo].t < s[i].t - 0.5 * window {
                lo += 1;
            }
            while hi < n && s[hi].t <= s[i].t + 0.5 * window {
                hi += 1;
            }
            oscillation(&s[lo..hi], &y1[lo..hi]).max(oscillation(&s[lo..hi], &y2[lo..hi]))
        })
        .collect()
}

/// Peak-to-peak of `v` less its least-squares line over the times of `s`.
fn oscillation(s: &[EndSample], v: &[f64]) -> f64 {
    let n = v.len();
    if n < 5 {
        return 0.0;
    }
    let mt = s.iter().map(|q| q.t).sum::<f64>() / n as f64;
    let mv = v.iter().sum::<f64>() / n as f64;
    let stt: f64 = s.iter().map(|q| (q.t - mt).powi(2)).sum();
    let stv: f64 = s.iter().zip(v).map(|(q, v)| (q.t - mt) * (v - mv)).sum();
    let k = if stt > 0.0 { stv / stt } else { 0.0 };
    let (mut a, mut b) = (f64::INFINITY, f64::NEG_INFINITY);
    for (q, v) in s.iter().zip(v) {
        let r = v - mv - k * (q.t - mt);
        a = a.min(r);
        b = b.max(r);
    }
    b - a
}

/// The mode spans of a run: per-sample modes from [`classify`], with changes shorter than
/// `min_duration` absorbed.
pub fn spans(s: &[EndSample], length: f64, center: (f64, f64), c: &ModeCriteria) -> Vec<ModeSpan> {
    let modes = classify(s, length, center, c);
    let mut out: Vec<ModeSpan> = Vec::new();
    let mut i = 0;
    while i < s.len() {
        let m = modes[i];
        let mut j = i;
        while j < s.len() && modes[j] == m {
            j += 1;
        }
        // At the end of the run too: the last samples' window is half empty, and a change
        // seen only there is the edge, not the fiber.
        let lasting = s[j - 1].t - s[i].t >= c.min_duration;
        match out.last() {
            Some(last) if last.mode == m || !lasting => {}
            _ => out.push(ModeSpan {
                mode: m,
                t_start: s[i].t,
                u_start: s[i].u,
                frequency_hz: None,
                amplitude: None,
            }),
        }
        i = j;
    }
    // Frequency and amplitude of the flapping spans from the end-point y.
    for k in 0..out.len() {
        if out[k].mode != Mode::Flapping {
            continue;
        }
        let t_end = out.get(k + 1).map_or(f64::INFINITY, |n| n.t_start);
        let track: Vec<(f64, f64)> = s
            .iter()
            .filter(|q| q.t >= out[k].t_start && q.t < t_end)
            .map(|q| (q.t, q.end1.1))
            .collect();
        out[k].frequency_hz = crossing_frequency(&track);
        let (a, b) = track
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
                (a.min(p.1), b.max(p.1))
            });
        out[k].amplitude = (b > a).then_some(0.5 * (b - a));
    }
    out
}

/// Dominant frequency [Hz] of a sampled signal from its crossings of the mean (linearly
/// interpolated), or None with fewer than three crossings.
pub fn crossing_frequency(samples: &[(f64, f64)]) -> Option<f64> {
    if samples.len() < 3 {
        return None;
    }
    let mean = samples.iter().map(|s| s.1).sum::<f64>() / samples.len() as f64;
    let mut crossings = Vec::new();
    for w in samples.windows(2) {
        let (a, b) = (w[0].1 - mean, w[1].1 - mean);
        if a == 0.0 || a * b < 0.0 {
            crossings.push(w[0].0 + (w[1].0 - w[0].0) * a / (a - b));
        }
    }
    if crossings.len() < 3 {
        return None;
    }
    let span = crossings[crossings.len() - 1] - crossings[0];
    Some((crossings.len() - 1) as f64 / (2.0 * span))
}

/// The vortex-shedding onset from the lift: the first time [s] after which the oscillation
/// of `lift` (peak-to-peak less trend over `window` s) exceeds `fraction` of the mean |drag|
/// over the same window, for at least `min_duration` s. Returns (t, index).
pub fn shedding_onset(
    t: &[f64],
    lift: &[f64],
    drag: &[f64],
    window: f64,
    fraction: f64,
    min_duration: f64,
) -> Option<(f64, usize)> {
    let n = t.len();
    let samples: Vec<EndSample> = t
        .iter()
        .map(|&t| EndSample {
            t,
            u: 0.0,
            end1: (0.0, 0.0),
            end2: (0.0, 0.0),
        })
        .collect();
    let (mut lo, mut hi) = (0, 0);
    let mut start: Option<usize> = None;
    for i in 0..n {
        while lo < n && t[lo] < t[i] - 0.5 * window {
            lo += 1;
        }
        while hi < n && t[hi] <= t[i] + 0.5 * window {
            hi += 1;
        }
        let d = drag[lo..hi].iter().map(|d| d.abs()).sum::<f64>() / (hi - lo).max(1) as f64;
        let on = d > 0.0 && oscillation(&samples[lo..hi], &lift[lo..hi]) > fraction * d;
        match (on, start) {
            (true, None) => start = Some(i),
            (false, Some(_)) => start = None,
            (true, Some(s)) if t[i] - t[s] >= min_duration => return Some((t[s], s)),
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const L: f64 = 0.033;
    const C: (f64, f64) = (0.1, 0.045);

    fn track(f: impl Fn(f64) -> ((f64, f64), (f64, f64))) -> Vec<EndSample> {
        (0..3000)
            .map(|i| {
                let t = i as f64 * 1e-3;
                let (end1, end2) = f(t);
                EndSample {
                    t,
                    u: 2.0 * t,
                    end1,
                    end2,
                }
            })
            .collect()
    }

    #[test]
    fn steady_u_after_straight() {
        // Straight until 0.5 s, then the ends move downstream symmetrically.
        let s = track(|t| {
            let d = if t < 0.5 {
                0.0
            } else {
                (t - 0.5).min(0.2) * 0.05
            };
            ((C.0 + d, C.1 - 0.015), (C.0 + d, C.1 + 0.015))
        });
        let sp = spans(&s, L, C, &ModeCriteria::default());
        let modes: Vec<Mode> = sp.iter().map(|m| m.mode).collect();
        assert_eq!(modes, vec![Mode::Straight, Mode::UShape]);
        // 0.05 L downstream = 1.65 mm at 0.05 m/s: t = 0.533 s.
        assert!((sp[1].t_start - 0.533).abs() < 0.003, "{:?}", sp[1]);
        assert!((sp[1].u_start - 2.0 * sp[1].t_start).abs() < 1e-12);
    }

    #[test]
    fn oscillating_ends_flap_then_meet() {
        // U until 1 s, flapping at 12 Hz until 2 s, then the ends close.
        let s = track(|t| {
            let d = 0.012;
            if t < 1.0 {
                ((C.0 + d, C.1 - 0.012), (C.0 + d, C.1 + 0.012))
            } else if t < 2.0 {
                let a = 0.006 * (2.0 * std::f64::consts::PI * 12.0 * t).sin();
                ((C.0 + d, C.1 - 0.012 + a), (C.0 + d, C.1 + 0.012 - a))
            } else {
                ((C.0 + 0.014, C.1 - 0.001), (C.0 + 0.014, C.1 + 0.001))
            }
        });
        let sp = spans(&s, L, C, &ModeCriteria::default());
        let modes: Vec<Mode> = sp.iter().map(|m| m.mode).collect();
        assert_eq!(
            modes,
            vec![Mode::UShape, Mode::Flapping, Mode::Closed],
            "{sp:?}"
        );
        // The window (0.1 s) sees the oscillation half a window early at most.
        assert!((sp[1].t_start - 1.0).abs() < 0.05, "{:?}", sp[1]);
        assert!((sp[2].t_start - 2.0).abs() < 0.06, "{:?}", sp[2]);
        let f = sp[1].frequency_hz.unwrap();
        assert!((f - 12.0).abs() < 0.2, "frequency {f}");
        assert!((sp[1].amplitude.unwrap() - 0.006).abs() < 3e-4);
    }

    #[test]
    fn ends_swinging_together_flap_and_a_small_swing_does_not() {
        // A U whose two ends swing in phase at 10 Hz from 1 s: the separation stays constant,
        // each end's y moves by 2a peak to peak. 2a = 0.3 L flaps (threshold 0.2 L); 2a =
        // 0.08 L stays a U (its asymmetry, 2a at most, stays under the 0.1 L of `symmetry`).
        for (p2p, flaps) in [(0.3 * L, true), (0.08 * L, false)] {
            let s = track(|t| {
                let d = 0.012;
                let a = if t < 1.0 {
                    0.0
                } else {
                    0.5 * p2p * (2.0 * std::f64::consts::PI * 10.0 * t).sin()
                };
                ((C.0 + d, C.1 - 0.012 + a), (C.0 + d, C.1 + 0.012 + a))
            });
            let sp = spans(&s, L, C, &ModeCriteria::default());
            let modes: Vec<Mode> = sp.iter().map(|m| m.mode).collect();
            if flaps {
                assert_eq!(modes, vec![Mode::UShape, Mode::Flapping], "{sp:?}");
                assert!((sp[1].t_start - 1.0).abs() < 0.05, "{:?}", sp[1]);
                let f = sp[1].frequency_hz.unwrap();
                assert!((f - 10.0).abs() < 0.2, "frequency {f}");
                assert!((sp[1].amplitude.unwrap() - 0.5 * p2p).abs() < 3e-4);
            } else {
                assert_eq!(modes, vec![Mode::UShape], "{sp:?}");
            }
        }
    }

    #[test]
    fn shedding_onset_from_lift() {
        let t: Vec<f64> = (0..3000).map(|i| i as f64 * 1e-3).collect();
        let drag: Vec<f64> = t.iter().map(|&t| 10.0 + 20.0 * t).collect();
        let lift: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 1.2 {
                    0.0
                } else {
                    8.0 * (2.0 * std::f64::consts::PI * 30.0 * t).sin()
                }
            })
            .collect();
        let (on, _) = shedding_onset(&t, &lift, &drag, 0.1, 0.1, 0.05).unwrap();
        assert!((on - 1.2).abs() < 0.06, "onset {on}");
        assert!(shedding_onset(&t, &vec![0.0; t.len()], &drag, 0.1, 0.1, 0.05).is_none());
    }
}
