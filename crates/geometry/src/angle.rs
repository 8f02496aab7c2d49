//! Angles: headings in the half-open interval `(−π, π]`.

use std::f64::consts::PI;

/// `a` (rad) wrapped into `(−π, π]`.
///
/// An angle already in `(−π, π]` is returned unchanged (bit for bit); others are reduced with
/// [`f64::rem_euclid`] by `2π`. Non-finite input stays non-finite (NaN).
///
/// ```
/// use nlslam_geometry::wrap_angle;
/// use std::f64::consts::PI;
/// assert_eq!(wrap_angle(0.3), 0.3);
/// assert_eq!(wrap_angle(-PI), PI);
/// assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
/// assert!((wrap_angle(-2.5 * PI) + 0.5 * PI).abs() < 1e-12);
/// ```
#[inline]
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let r = a.rem_euclid(2.0 * PI);
    if r > PI { r - 2.0 * PI } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wraps_into_the_half_open_interval() {
        for k in -400..400 {
            let a = k as f64 * 0.0731;
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            // the same direction
            assert!((w.sin() - a.sin()).abs() < 1e-9 && (w.cos() - a.cos()).abs() < 1e-9);
        }
    }

    #[test]
    fn in_range_angles_are_unchanged_bit_for_bit() {
        for a in [
            0.0,
            -0.0,
            1e-300,
            -1e-300,
            1.0,
            -1.0,
            PI,
            -PI + 1e-15,
            3.0,
            -3.0,
        ] {
            assert_eq!(wrap_angle(a).to_bits(), a.to_bits(), "{a}");
        }
    }

    #[test]
    fn the_boundary_is_pi_not_minus_pi() {
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(PI), PI);
        assert!(wrap_angle(f64::NAN).is_nan());
    }
}
