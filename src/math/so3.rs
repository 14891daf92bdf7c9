//! SO(3): hat map, exponential (Rodrigues) and logarithm.

use nalgebra::{Matrix3, Vector3};

/// The skew-symmetric matrix ŵ with ŵ x = w × x.
pub fn hat(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

/// exp(ŵ) for any rotation vector w (angle |w| about w/|w|).
pub fn exp(w: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = w.norm_squared();
    let (a, b) = if theta2 < 1e-12 {
        // Taylor series: sin θ/θ and (1 − cos θ)/θ², exact to f64 here.
        (1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0)
    } else {
        let theta = theta2.sqrt();
        let half = 0.5 * theta;
        // (1 − cos θ)/θ² written without the cancellation of 1 − cos θ.
        (theta.sin() / theta, 0.5 * (half.sin() / half).powi(2))
    };
    let k = hat(w);
    Matrix3::identity() + k * a + k * k * b
}

/// The rotation vector w with exp(ŵ) = R and |w| ≤ π.
///
/// Accurate across the whole range, including angles at and near π where the
/// skew part of R vanishes and the axis is read from the symmetric part.
pub fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    let skew = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
    let cos = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let sin = 0.5 * skew.norm();
    let theta = sin.atan2(cos);
    if theta < 1e-6 {
        // w ≈ skew/2 · (1 + θ²/6): the error of the series is O(θ⁴).
        return skew * (0.5 + theta * theta / 12.0);
    }
    if cos > -0.9 {
        return skew * (theta / (2.0 * sin));
    }
    // Near π: R + Rᵀ = 2 cos θ I + 2 (1 − cos θ) a aᵀ; take the largest column.
    let s = (r + r.transpose()) * 0.5 - Matrix3::identity() * cos;
    let i = (0..3).max_by(|&a, &b| s[(a, a)].total_cmp(&s[(b, b)])).unwrap_or(0);
    let mut axis = s.column(i).into_owned() / (s[(i, i)] * (1.0 - cos)).max(f64::MIN_POSITIVE).sqrt();
    axis /= axis.norm();
    // The symmetric part fixes the axis up to sign; the skew part picks it.
    if axis.dot(&skew) < 0.0 {
        axis = -axis;
    }
    axis * theta
}

/// Is `r` a rotation: orthonormal with determinant +1, to `tol`?
pub fn is_rotation(r: &Matrix3<f64>, tol: f64) -> bool {
    r.iter().all(|x| x.is_finite())
        && (r.transpose() * r - Matrix3::identity()).amax() <= tol
        && (r.determinant() - 1.0).abs() <= tol
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn log_inverts_exp_over_the_whole_range() {
        let axis = Vector3::new(0.3, -0.5, 0.8).normalize();
        for &theta in &[0.0, 1e-9, 1e-4, 0.5, 2.0, 3.0, 3.1, std::f64::consts::PI - 1e-9] {
            let w = axis * theta;
            let back = log(&exp(&w));
            assert_relative_eq!(back, w, epsilon = 1e-9);
        }
    }

    #[test]
    fn exp_is_a_rotation() {
        let r = exp(&Vector3::new(1.0, 2.0, -0.5));
        assert!(is_rotation(&r, 1e-12));
    }
}
