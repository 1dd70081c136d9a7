//! Periodic boundary in x (docs/method.md §2.5): positions wrap into [0, L_x); pair distances use
//! the minimum image (done by the neighbor search, [`crate::neighbors`]).

/// Wraps `x` into [0, length).
#[inline(always)]
pub fn wrap(x: f64, length: f64) -> f64 {
    let mut w = x;
    if w >= length {
        w -= length;
    } else if w < 0.0 {
        w += length;
    }
    // A particle never moves more than one period per step; rem_euclid handles the rest and
    // the rounding case x = −tiny → length.
    if !(0.0..length).contains(&w) {
        w = w.rem_euclid(length);
        if w >= length {
            w = 0.0;
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::wrap;

    #[test]
    fn wraps_into_period() {
        assert_eq!(wrap(0.41, 0.4), 0.41 - 0.4);
        assert_eq!(wrap(-0.01, 0.4), -0.01 + 0.4);
        assert_eq!(wrap(0.2, 0.4), 0.2);
        // In range: x itself, to the bit (x − L + L is 0.09999999999999998 here).
        assert_eq!(wrap(0.1, 0.4), 0.1);
        // One period below: x + L, to the bit (through x − 2L it comes out 0.10000000000000009).
        assert_eq!(wrap(-0.3, 0.4), -0.3 + 0.4);
        assert_eq!(wrap(0.4, 0.4), 0.0);
        let w = wrap(-1e-18, 0.4);
        assert!((0.0..0.4).contains(&w));
        assert!((wrap(2.05, 0.4) - 0.05).abs() < 1e-12);
    }
}
