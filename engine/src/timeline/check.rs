//! Whether a track's path between two keys stays in its property's range.
//! Linear and eased segments run along the straight line between the keys;
//! a Catmull-Rom segment lies in the convex hull of its four Bézier control
//! points, so checking those is enough (and conservative). A direction must
//! also keep away from zero: some plane at [`MIN_DIRECTION`] from the origin
//! must have the whole hull on one side.

use super::props::{Range, MIN_DIRECTION};
use super::{Ease, Key};
use glam::Vec3;

/// Whether the path from `keys[n - 1]` to `keys[n]` stays in `range`, the
/// first `arity` components compared.
pub fn segment_in_range(keys: &[Key], n: usize, range: &Range, arity: usize) -> bool {
    let (a, b) = (keys[n - 1].value, keys[n].value);
    let hull: [[f32; 3]; 4] = match keys[n].ease {
        // The value jumps from one checked key to the other.
        Ease::Hold => return true,
        Ease::Spline => {
            let p0 = keys[n.saturating_sub(2)].value;
            let p3 = keys[(n + 1).min(keys.len() - 1)].value;
            [a, core::array::from_fn(|i| a[i] + (b[i] - p0[i]) / 6.0), core::array::from_fn(|i| b[i] - (p3[i] - a[i]) / 6.0), b]
        }
        _ => [a, a, b, b],
    };
    let inside = hull.iter().all(|p| p[..arity].iter().all(|&x| range.contains(x)));
    inside && (!range.direction || away_from_zero(&hull.map(Vec3::from)))
}

/// Whether a plane at [`MIN_DIRECTION`] from the origin has all of `hull` on
/// its far side; the candidate normals are the closest point of the chord to
/// the origin, the inner control points and the chord's midpoint.
fn away_from_zero(hull: &[Vec3; 4]) -> bool {
    let (a, ab) = (hull[0], hull[3] - hull[0]);
    let f = if ab.length_squared() > 0.0 { (-a.dot(ab) / ab.length_squared()).clamp(0.0, 1.0) } else { 0.0 };
    [a + ab * f, hull[1], hull[2], hull[0] + hull[3]]
        .iter()
        .filter_map(|d| d.try_normalize())
        .any(|d| hull.iter().all(|p| p.dot(d) >= MIN_DIRECTION))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::timeline::props::{DIRECTION, LENGTH};

    fn keys(values: &[[f32; 3]], ease: Ease) -> [Key; 3] {
        core::array::from_fn(|i| Key { t: i as f32, value: values[i], ease })
    }

    #[test]
    fn a_linear_path_through_zero_is_refused_and_one_beside_it_is_not() {
        let through = keys(&[[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, -1.0, 0.0]], Ease::Linear);
        assert!(!segment_in_range(&through, 1, &DIRECTION, 3));
        let beside = keys(&[[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]], Ease::InOut);
        assert!(segment_in_range(&beside, 1, &DIRECTION, 3));
        let held = keys(&[[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, -1.0, 0.0]], Ease::Hold);
        assert!(segment_in_range(&held, 1, &DIRECTION, 3), "a held value jumps over zero");
    }

    #[test]
    fn a_spline_that_overshoots_its_range_is_refused() {
        // 1 → 0.01 → 0.01: the curve leaves the middle key still falling and dips below zero.
        let dip = keys(&[[1.0; 3], [0.01; 3], [0.01; 3]], Ease::Spline);
        assert!(segment_in_range(&dip, 1, &LENGTH, 1));
        assert!(!segment_in_range(&dip, 2, &LENGTH, 1));
        assert!(crate::timeline::sample(&dip, 1.25)[0] < 0.0, "the dip is real");
        let gentle = keys(&[[1.0; 3], [2.0; 3], [3.0; 3]], Ease::Spline);
        assert!(segment_in_range(&gentle, 1, &LENGTH, 1) && segment_in_range(&gentle, 2, &LENGTH, 1));
    }
}
