//! Element bending group, Eqs. (16)–(18), in 2D (docs/method.md §2.2).
//!
//! For the group (a, b, c) = (b−1, b, b+1): e1 = r_b − r_a, e2 = r_c − r_b, the signed turning
//! angle θ_b = atan2(e1 × e2, e1 · e2) (positive counter-clockwise, 0 for a straight chain), the
//! scalar moment (Eq. 18, with the factor c_M folded into `stiffness` = c_M·EI)
//!
//!   M_b = c_M EI (θ_b − θ⁰) / (|r_ba| + |r_bc|),
//!
//! and the forces (Eq. 17 on each arm, the other arm carrying −M_b so the group has no net
//! torque, the middle particle taking the balance)
//!
//!   F_a = +M_b perp(r_ab)/|r_ab|²,  F_c = −M_b perp(r_cb)/|r_cb|²,  F_b = −(F_a + F_c),
//!
//! with perp(v) = ẑ × v = (−v_y, v_x). ΣF = 0 and the torque about any point is zero; the
//! forces are perpendicular to the arms, and with K_b = c_M EI/(|r_ba| + |r_bc|) held fixed
//! they are −∇ of ½K_b(θ_b − θ⁰)².

/// (θ_b, |r_ba|, |r_bc|) of the group a–b–c.
#[inline]
pub fn turning_angle(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> (f64, f64, f64) {
    let e1 = [b[0] - a[0], b[1] - a[1]];
    let e2 = [c[0] - b[0], c[1] - b[1]];
    let cross = e1[0] * e2[1] - e1[1] * e2[0];
    let dot = e1[0] * e2[0] + e1[1] * e2[1];
    (cross.atan2(dot), e1[0].hypot(e1[1]), e2[0].hypot(e2[1]))
}

/// Forces [F_a, F_b, F_c] [N per m of depth] of the bending group a–b–c with
/// `stiffness` = c_M·EI [N m²] and rest angle `theta0` [rad].
#[inline]
pub fn group_forces(
    a: [f64; 2],
    b: [f64; 2],
    c: [f64; 2],
    stiffness: f64,
    theta0: f64,
) -> [[f64; 2]; 3] {
    let (theta, l1, l2) = turning_angle(a, b, c);
    let m = stiffness * (theta - theta0) / (l1 + l2);
    let rab = [a[0] - b[0], a[1] - b[1]];
    let rcb = [c[0] - b[0], c[1] - b[1]];
    let fa = [-m * rab[1] / (l1 * l1), m * rab[0] / (l1 * l1)];
    let fc = [m * rcb[1] / (l2 * l2), -m * rcb[0] / (l2 * l2)];
    [fa, [-(fa[0] + fc[0]), -(fa[1] + fc[1])], fc]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_straightens_the_group() {
        // a = (−1, 0), b = (0, 0), c above the x axis: a and c pushed to −y, b to +y.
        let f = group_forces([-1.0, 0.0], [0.0, 0.0], [1.0, 0.5], 1.0, 0.0);
        assert!(f[0][1] < 0.0 && f[2][1] < 0.0 && f[1][1] > 0.0, "{f:?}");
        let (t, _, _) = turning_angle([-1.0, 0.0], [0.0, 0.0], [1.0, 0.5]);
        assert!((t - 0.5f64.atan()).abs() < 1e-15);
    }
}
