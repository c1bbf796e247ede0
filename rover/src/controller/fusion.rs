//! Command fusion exactly as thesis 3.2.1: weight each trajectory, add the
//! vectors, and divide by the sum of |weight x magnitude| so the weights act
//! relative to each other while the result stays within [-1, 1].
//! Zero-magnitude outputs are skipped: that behaviour has nothing to say.

use crate::geo::Vector2;

/// Fuses `(trajectory, weight)` pairs. Returns zero when nothing contributes.
pub fn fuse(inputs: &[(Vector2, f64)]) -> Vector2 {
    let (mut x, mut y, mut total) = (0.0, 0.0, 0.0);
    for &(trajectory, weight) in inputs {
        if trajectory.is_zero() || weight == 0.0 {
            continue;
        }
        let scaled = Vector2::new(trajectory.magnitude * weight, trajectory.direction);
        let (dx, dy) = scaled.to_cartesian();
        x += dx;
        y += dy;
        total += scaled.magnitude.abs();
    }
    if total == 0.0 {
        return Vector2::ZERO;
    }
    Vector2::from_cartesian(x / total, y / total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_worked_example() {
        // (1, 45 deg) x 2 + (0.5, 0 deg) x 1, divided by 2.5.
        let out = fuse(&[
            (Vector2::new(1.0, 45f64.to_radians()), 2.0),
            (Vector2::new(0.5, 0.0), 1.0),
        ]);
        assert!(
            (out.magnitude - 0.952).abs() < 0.001,
            "magnitude {}",
            out.magnitude
        );
        let deg = out.direction.to_degrees();
        assert!((deg - 36.45).abs() < 0.05, "direction {deg}");
    }

    #[test]
    fn zero_outputs_are_skipped_not_averaged_in() {
        let alone = fuse(&[(Vector2::new(0.6, 0.3), 1.0)]);
        let with_zero = fuse(&[(Vector2::new(0.6, 0.3), 1.0), (Vector2::new(0.0, 1.0), 5.0)]);
        assert_eq!(alone, with_zero);
        // A single behaviour's output comes out normalised to unit length.
        assert!((alone.magnitude - 1.0).abs() < 1e-12);
        assert!((alone.direction - 0.3).abs() < 1e-12);
    }

    #[test]
    fn nothing_to_fuse_is_zero_and_never_nan() {
        assert_eq!(fuse(&[]), Vector2::ZERO);
        assert_eq!(fuse(&[(Vector2::ZERO, 1.0)]), Vector2::ZERO);
        let opposed = fuse(&[
            (Vector2::new(1.0, 0.0), 1.0),
            (Vector2::new(1.0, std::f64::consts::PI), 1.0),
        ]);
        assert!(opposed.magnitude < 1e-12 && opposed.magnitude.is_finite());
    }

    #[test]
    fn result_stays_within_bounds() {
        for i in 0..50 {
            let a = i as f64 * 0.37;
            let out = fuse(&[
                (Vector2::new(1.0, a), 3.0),
                (Vector2::new(-0.7, -a), 1.5),
                (Vector2::new(0.2, 2.0 * a), 0.5),
            ]);
            assert!(out.magnitude <= 1.0 + 1e-12, "{out:?}");
        }
    }
}
