//! Body force schedule g(t). The paper's ramp, Eq. (2): g_x = 0.8 + 3t m/s² for t ≤ 3 s and
//! 9.8 m/s² after, is the piecewise-linear schedule through (0, 0.8) and (3, 9.8).

use serde::{Deserialize, Serialize};

/// A scalar function of time [m/s²]: a constant, or piecewise linear through (t [s], value)
/// points with constant extrapolation before the first and after the last point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Schedule {
    /// The same value at every time.
    Constant(f64),
    /// Points `[[t0, g0], [t1, g1], …]` with strictly increasing t.
    Table(Vec<[f64; 2]>),
}

impl Default for Schedule {
    fn default() -> Self {
        Schedule::Constant(0.0)
    }
}

impl Schedule {
    /// The paper's Eq. (2).
    pub fn paper_ramp() -> Self {
        Schedule::Table(vec![[0.0, 0.8], [3.0, 9.8]])
    }

    /// Value at time `t` [s].
    pub fn at(&self, t: f64) -> f64 {
        match self {
            Schedule::Constant(g) => *g,
            Schedule::Table(pts) => {
                let first = pts[0];
                let last = pts[pts.len() - 1];
                if t <= first[0] {
                    return first[1];
                }
                if t >= last[0] {
                    return last[1];
                }
                let i = pts.partition_point(|p| p[0] <= t);
                let (p0, p1) = (pts[i - 1], pts[i]);
                p0[1] + (p1[1] - p0[1]) * (t - p0[0]) / (p1[0] - p0[0])
            }
        }
    }

    /// Largest |value| over [0, t_end] (the extremes of a piecewise-linear function are at its
    /// nodes or ends).
    pub fn max_abs(&self, t_end: f64) -> f64 {
        match self {
            Schedule::Constant(g) => g.abs(),
            Schedule::Table(pts) => pts
                .iter()
                .filter(|p| p[0] <= t_end)
                .map(|p| p[1].abs())
                .fold(self.at(0.0).abs().max(self.at(t_end).abs()), f64::max),
        }
    }

    /// Largest |value| over all time: the schedule holds its last node's value after it, so
    /// this is the largest |value| at a node. What a case's physics may be sized from without
    /// depending on when the run is stopped.
    pub fn max_abs_ever(&self) -> f64 {
        self.max_abs(f64::INFINITY)
    }

    /// ∫_0^t_end value dt [m/s]: the speed a frictionless fluid would reach.
    pub fn integral(&self, t_end: f64) -> f64 {
        let n = 2000;
        let dt = t_end / n as f64;
        (0..n)
            .map(|i| 0.5 * (self.at(i as f64 * dt) + self.at((i + 1) as f64 * dt)) * dt)
            .sum()
    }

    /// Checks the table; returns a description of the problem.
    pub fn check(&self) -> Result<(), String> {
        match self {
            Schedule::Constant(g) if !g.is_finite() => Err("must be finite".into()),
            Schedule::Constant(_) => Ok(()),
            Schedule::Table(pts) => {
                if pts.is_empty() {
                    return Err("needs at least one [t, g] point".into());
                }
                if pts.iter().flatten().any(|v| !v.is_finite()) {
                    return Err("points must be finite".into());
                }
                if pts.windows(2).any(|w| w[1][0] <= w[0][0]) {
                    return Err("times must increase strictly".into());
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_ramp_eq2() {
        let g = Schedule::paper_ramp();
        assert!((g.at(0.0) - 0.8).abs() < 1e-15);
        assert!((g.at(1.0) - 3.8).abs() < 1e-12);
        assert!((g.at(3.0) - 9.8).abs() < 1e-12);
        assert!((g.at(4.0) - 9.8).abs() < 1e-12);
        // u(t) = 0.8t + 1.5t² without drag: 2.3 m/s at 1 s.
        assert!((g.integral(1.0) - 2.3).abs() < 1e-9);
        assert!((g.max_abs(4.0) - 9.8).abs() < 1e-12);
        assert!((g.max_abs(1.0) - 3.8).abs() < 1e-12);
        assert!((g.max_abs_ever() - 9.8).abs() < 1e-12);
        assert_eq!(Schedule::Constant(-2.5).max_abs_ever(), 2.5);
    }

    /// A table whose nodes are not at t = 0: the interpolation's offsets in t matter (the
    /// paper's ramp starts at 0, where t − t0 and t + t0 agree). Reached exactly.
    #[test]
    fn interpolates_between_nodes_away_from_zero() {
        let g = Schedule::Table(vec![[1.0, 2.0], [3.0, 6.0], [5.0, 0.0]]);
        assert_eq!(g.at(2.0), 4.0);
        assert_eq!(g.at(4.0), 3.0);
        assert_eq!(g.at(0.5), 2.0);
        assert_eq!(g.at(6.0), 0.0);
    }

    #[test]
    fn bad_tables() {
        assert!(Schedule::Table(vec![]).check().is_err());
        assert!(Schedule::Table(vec![[1.0, 0.0], [1.0, 2.0]])
            .check()
            .is_err());
        assert!(Schedule::Constant(f64::NAN).check().is_err());
    }
}
