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
        (libm::sin(theta) / theta, 0.5 * (libm::sin(half) / half).powi(2))
    };
    let k = hat(w);
    Matrix3::identity() + k * a + k * k * b
}

/// The rotation vector w with exp(ŵ) = R and |w| ≤ π.
///
/// Accurate across the whole range, including angles at and near π where the
/// skew part of R vanishes and the axis is read from the symmetric part. At
/// exactly π, where w and −w are both logarithms, the one whose largest
/// component (in magnitude) is positive is returned.
pub fn log(r: &Matrix3<f64>) -> Vector3<f64> {
    let skew = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]);
    let cos = ((r.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let sin = 0.5 * skew.norm();
    let theta = libm::atan2(sin, cos);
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
    // Column i is (1 − cos θ) a_i a, and |a_i|² ≥ 1/3: normalising it gives ±a.
    let mut axis = s.column(i).normalize();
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
    use std::f64::consts::PI;

    /// Unit axes in every octant, each with a different largest component
    /// and sign of it, and the six coordinate axes.
    fn axes() -> Vec<Vector3<f64>> {
        let mut out: Vec<Vector3<f64>> = (0..24)
            .map(|k| {
                let k = f64::from(k);
                Vector3::new((1.3 * k + 0.4).sin(), (2.1 * k + 1.1).cos(), (0.7 * k + 2.0).sin()).normalize()
            })
            .collect();
        for i in 0..3 {
            out.push(Vector3::ith(i, 1.0));
            out.push(Vector3::ith(i, -1.0));
        }
        out
    }

    /// The rotation by θ about the unit axis a, written in a frame (a, b, c)
    /// rather than by Rodrigues' formula: a stays, b turns toward c.
    fn rotation_about(a: &Vector3<f64>, theta: f64) -> Matrix3<f64> {
        let b = a.cross(&if a.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() }).normalize();
        let c = a.cross(&b);
        let (s, co) = theta.sin_cos();
        a * a.transpose() + (b * co + c * s) * b.transpose() + (c * co - b * s) * c.transpose()
    }

    /// |x − y| ≤ tol · |y|, the relative error the series and branches must meet.
    fn assert_near(x: &Vector3<f64>, y: &Vector3<f64>, tol: f64, what: &str) {
        let err = (x - y).norm();
        assert!(err <= tol * y.norm(), "{what}: {x} against {y}, error {err:e}, relative {:e}", err / y.norm());
    }

    #[test]
    fn exp_is_the_rotation_about_the_axis_by_the_angle() {
        for a in axes() {
            for theta in [1e-3, 0.3, 1.0, 2.0, 3.0, PI - 1e-6, PI] {
                let err = (exp(&(a * theta)) - rotation_about(&a, theta)).amax();
                assert!(err < 4e-15, "θ = {theta} about {a}: error {err:e}");
            }
            assert_eq!(exp(&Vector3::zeros()), Matrix3::identity());
        }
    }

    #[test]
    fn exp_of_a_small_angle_has_the_skew_part_sin_theta() {
        // Below θ = 1e-6 exp switches to its series; the skew part
        // (R − Rᵀ)/2 = sin θ â is exact to rounding there, so compare it
        // relative to sin θ. The symmetric part differs from I by θ²/2, below
        // the rounding of the ones on the diagonal.
        for a in axes() {
            for theta in [1e-9, 3e-7, 9.9e-7, 1.01e-6, 1e-4] {
                let r = exp(&(a * theta));
                let skew = Vector3::new(r[(2, 1)] - r[(1, 2)], r[(0, 2)] - r[(2, 0)], r[(1, 0)] - r[(0, 1)]) * 0.5;
                assert_near(&skew, &(a * theta.sin()), 2e-15, &format!("θ = {theta} about {a}"));
            }
        }
        // About an axis in the x–y plane, R₀₁ and R₁₀ get nothing from the skew
        // part: their mean is (1 − cos θ) a₀a₁ = 2 sin²(θ/2) a₀a₁, to the last bit.
        let a = Vector3::new(0.6, 0.8, 0.0);
        for theta in [1e-7, 9.9e-7, 1e-3] {
            let r = exp(&(a * theta));
            let want = 2.0 * (0.5 * theta).sin().powi(2) * a.x * a.y;
            let got = 0.5 * (r[(0, 1)] + r[(1, 0)]);
            assert!((got - want).abs() <= 1e-15 * want, "θ = {theta}: {got} against {want}");
        }
    }

    #[test]
    fn log_inverts_exp_over_the_whole_range() {
        // Relative to the angle: returning 0 for a tiny angle, or a branch's
        // formula where it loses digits, fails. exp keeps the skew part of a
        // tiny rotation to the last bit; the rotation built in a frame keeps
        // it only to 1e-16 absolute, so it is compared for angles above 0.01.
        let angles = [1e-12, 1e-9, 3e-7, 9.9e-7, 1.01e-6, 1e-5, 1e-4, 0.01, 0.3, 0.5, 1.0, 2.0, 2.6, 2.8, 3.0, 3.1];
        for a in axes() {
            for theta in angles {
                let w = a * theta;
                assert_near(&log(&exp(&w)), &w, 1e-14, &format!("log(exp) at θ = {theta} about {a}"));
                if theta >= 0.01 {
                    assert_near(&log(&rotation_about(&a, theta)), &w, 1e-14, &format!("θ = {theta} about {a}"));
                }
            }
        }
        assert_eq!(log(&Matrix3::identity()), Vector3::zeros());
    }

    #[test]
    fn log_near_pi_points_along_the_axis_not_against_it() {
        // The skew part is 2 sin θ â, as small as 2·10⁻¹² here, but it still
        // says which of ±a is the axis; axes with a negative largest
        // component are where reading the symmetric part alone goes wrong.
        for a in axes() {
            for k in 1..=12 {
                let theta = PI - 10f64.powi(-k);
                let w = a * theta;
                let tol = 1e-15 + 1e-16 * 10f64.powi(k); // the angle is read from rounded entries
                assert_near(&log(&rotation_about(&a, theta)), &w, tol, &format!("π − 1e-{k} about {a}"));
                assert_near(&log(&exp(&w)), &w, tol, &format!("log(exp) at π − 1e-{k} about {a}"));
            }
        }
    }

    #[test]
    fn log_at_exactly_pi_takes_the_axis_whose_largest_component_is_positive() {
        // 2aaᵀ − I is the rotation by π about ±a, symmetric to the last bit:
        // both signs are logarithms, and the one returned is the one documented.
        for a in axes() {
            let i = a.iamax();
            let canonical = if a[i] > 0.0 { a } else { -a };
            let r = a * a.transpose() * 2.0 - Matrix3::identity();
            assert_near(&log(&r), &(canonical * PI), 1e-15, &format!("π about {a}"));
            let back = log(&exp(&(a * PI)));
            let err = (back - a * PI).norm().min((back + a * PI).norm());
            assert!(err < 1e-14, "log(exp(π a)) = {back} for a = {a}");
        }
    }

    #[test]
    fn is_rotation_refuses_reflections_shears_and_scalings() {
        assert!(is_rotation(&Matrix3::identity(), 1e-12));
        assert!(is_rotation(&exp(&Vector3::new(1.0, 2.0, -0.5)), 1e-12));
        let reflection = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, -1.0)); // orthonormal, det −1
        let shear = Matrix3::new(1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0); // det 1, not orthonormal
        let scaled = Matrix3::identity() * (1.0 + 1e-6);
        let mut nan = Matrix3::identity();
        nan[(1, 2)] = f64::NAN;
        for (m, what) in [(reflection, "reflection"), (shear, "shear"), (scaled, "scaling"), (nan, "NaN")] {
            assert!(!is_rotation(&m, 1e-9), "{what}");
        }
        // The tolerance is on both conditions.
        assert!(is_rotation(&scaled, 1e-5));
    }
}
