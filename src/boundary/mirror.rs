//! The geometry of the mirror walls at y = 0 and y = H, shared by the neighbor search (which
//! lists each particle's images) and the pair terms (which act with them). What an image
//! carries — mass, density, hydrostatic pressure, no-slip velocity, the Eq. (13) factor — is
//! the wall model of [`super::walls`].

/// Mirror walls at y = 0 and y = `height`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MirrorWalls {
    /// H [m].
    pub height: f64,
    /// g_y [m/s²] for the hydrostatic correction of the image pressure.
    pub g_y: f64,
    /// Factor on Eq. (13) for image partners (1 or 0).
    pub cohesion: f64,
    /// f/ν [1/(m s)]: an image at distance d from its wall has the streamwise viscous
    /// velocity −u − (f/ν) d² ([`super::walls::ImageVelocity::Balance`], f the outer flow's
    /// acceleration along the wall; set every step). Zero for the paper's mirror.
    pub curvature: f64,
}

/// The height of the mirror image of a point at `y` in the wall at `wall_y` [m]:
/// 2·wall_y − y.
#[inline(always)]
pub fn image_y(wall_y: f64, y: f64) -> f64 {
    2.0 * wall_y - y
}

#[cfg(test)]
mod tests {
    #[test]
    fn images_lie_across_the_wall() {
        assert_eq!(super::image_y(0.0, 0.002), -0.002);
        assert_eq!(super::image_y(0.09, 0.089), 0.091);
        // An image of an image is the point itself (to rounding).
        let y = 0.0371;
        assert!((super::image_y(0.09, super::image_y(0.09, y)) - y).abs() < 1e-15);
    }
}
