//! Closed-form angles of a spherical wrist: three revolute axes through one
//! point, in any directions (adjacent axes not parallel).
//!
//! Solves e^{ω̂₁θ₁} e^{ω̂₂θ₂} e^{ω̂₃θ₃} = R with the Paden–Kahan subproblems:
//! ω₃ is fixed by the last rotation, so e^{ω̂₁θ₁} e^{ω̂₂θ₂} ω₃ = R ω₃ gives
//! (θ₁, θ₂) by subproblem 2 (two solutions), then θ₃ by subproblem 1.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};

use crate::math::so3;

/// Why no wrist angles were returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WristError {
    /// The first and third axes line up (|sin| below the tolerance): θ₁ and
    /// θ₃ are not separately defined.
    Singular,
    /// No angles give R (possible only for a non-orthogonal wrist).
    Unreachable,
}

/// The closed-form inverse of a spherical wrist's rotation: unit axes
/// ω₁, ω₂, ω₃ at the zero angles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphericalWrist {
    axes: [Vector3<f64>; 3],
    /// Below this |ω₁ × (current ω₃)| the wrist counts as singular.
    pub singular_tol: f64,
}

impl SphericalWrist {
    /// A wrist with these axes at its zero angles; `None` if an axis is zero
    /// or two adjacent axes are parallel.
    pub fn new(axes: [Vector3<f64>; 3]) -> Option<Self> {
        if axes.iter().any(|a| a.norm() < 1e-12) {
            return None;
        }
        let axes = axes.map(|a| a.normalize());
        if axes[0].cross(&axes[1]).norm() < 1e-9 || axes[1].cross(&axes[2]).norm() < 1e-9 {
            return None;
        }
        Some(Self { axes, singular_tol: 1e-6 })
    }

    /// The unit axes ω₁, ω₂, ω₃ at the zero angles.
    pub fn axes(&self) -> &[Vector3<f64>; 3] {
        &self.axes
    }

    /// e^{ω̂₁θ₁} e^{ω̂₂θ₂} e^{ω̂₃θ₃}.
    pub fn rotation(&self, angles: [f64; 3]) -> Matrix3<f64> {
        let [a, b, c] = self.axes;
        so3::exp(&(a * angles[0])) * so3::exp(&(b * angles[1])) * so3::exp(&(c * angles[2]))
    }

    /// Both solutions (equal when the second is a double root), each angle in
    /// (−π, π].
    pub fn solve(&self, r: &Matrix3<f64>) -> Result<[[f64; 3]; 2], WristError> {
        let [w1, w2, w3] = self.axes;
        let p = w3;
        let q = r * w3;
        let c12 = w1.dot(&w2);
        let denom = c12 * c12 - 1.0;
        let alpha = (c12 * w2.dot(&p) - w1.dot(&q)) / denom;
        let beta = (c12 * w1.dot(&q) - w2.dot(&p)) / denom;
        let n = w1.cross(&w2);
        let gamma2 = (p.norm_squared() - alpha * alpha - beta * beta - 2.0 * alpha * beta * c12) / n.norm_squared();
        if gamma2 < -1e-9 {
            return Err(WristError::Unreachable);
        }
        let gamma = gamma2.max(0.0).sqrt();
        let mut out = [[0.0; 3]; 2];
        for (k, sign) in [1.0, -1.0].into_iter().enumerate() {
            let c = w1 * alpha + w2 * beta + n * (sign * gamma);
            if w1.cross(&c).norm() < self.singular_tol {
                return Err(WristError::Singular);
            }
            let t2 = subproblem1(&w2, &p, &c);
            let t1 = subproblem1(&w1, &c, &q);
            // θ₃ from a vector the last axis moves.
            let p3 = w3.cross(&w2).normalize();
            let q3 = so3::exp(&(w2 * -t2)) * so3::exp(&(w1 * -t1)) * r * p3;
            let t3 = subproblem1(&w3, &p3, &q3);
            out[k] = [t1, t2, t3];
        }
        Ok(out)
    }

    /// The solution nearest `current` (each angle shifted by whole turns to
    /// the closest equivalent).
    pub fn solve_nearest(&self, r: &Matrix3<f64>, current: [f64; 3]) -> Result<[f64; 3], WristError> {
        let [a, b] = self.solve(r)?.map(|s| [0, 1, 2].map(|i| current[i] + wrap(s[i] - current[i])));
        let dist = |s: &[f64; 3]| (0..3).map(|i| (s[i] - current[i]).powi(2)).sum::<f64>();
        Ok(if dist(&a) <= dist(&b) { a } else { b })
    }
}

/// Subproblem 1: the angle θ about unit ω that carries p onto q.
fn subproblem1(w: &Vector3<f64>, p: &Vector3<f64>, q: &Vector3<f64>) -> f64 {
    let u = p - w * w.dot(p);
    let v = q - w * w.dot(q);
    libm::atan2(w.dot(&u.cross(&v)), u.dot(&v))
}

/// An angle in (−π, π].
pub fn wrap(a: f64) -> f64 {
    let r = (a + PI).rem_euclid(2.0 * PI) - PI;
    if r <= -PI {
        r + 2.0 * PI
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn zyz_round_trip_and_singularity() {
        let w = SphericalWrist::new([Vector3::z(), Vector3::x(), Vector3::z()]).unwrap();
        let angles = [0.4, -1.1, 2.5];
        let r = w.rotation(angles);
        let s = w.solve_nearest(&r, [0.3, -1.0, 2.4]).unwrap();
        assert_relative_eq!(Vector3::from(s), Vector3::from(angles), epsilon = 1e-12);
        assert_eq!(w.solve(&w.rotation([0.3, 0.0, 0.2])), Err(WristError::Singular));
    }
}
