//! Tension, Eq. (15): T_ba = EA (r_ab/r⁰ − 1) r_ab/|r_ab|, r_ab = r_a − r_b: the force on b from
//! a; when the segment is stretched it pulls b toward a.

/// The force on particle b at (xb, yb) from particle a at (xa, ya) [N per m of depth]
/// (a gets the opposite).
#[inline]
pub fn force_on_b(xa: f64, ya: f64, xb: f64, yb: f64, ea: f64, rest_length: f64) -> (f64, f64) {
    let (dx, dy) = (xa - xb, ya - yb);
    let r = dx.hypot(dy);
    let t = ea * (r / rest_length - 1.0) / r;
    (t * dx, t * dy)
}

#[cfg(test)]
mod tests {
    #[test]
    fn stretched_pulls_together() {
        let (fx, fy) = super::force_on_b(1.1, 0.0, 0.0, 0.0, 100.0, 1.0);
        assert!((fx - 10.0).abs() < 1e-9 && fy == 0.0);
        let (fx, _) = super::force_on_b(0.9, 0.0, 0.0, 0.0, 100.0, 1.0);
        assert!((fx + 10.0).abs() < 1e-9);
    }
}
