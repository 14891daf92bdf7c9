//! SE(3): poses, twists (v, ω), exponential, logarithm, adjoint and the Lie
//! bracket.
//!
//! A twist ξ = (v, ω) is a spatial velocity when it describes ġ g⁻¹; a joint
//! twist of a revolute axis ω through point q is (−ω × q, ω), of a prismatic
//! axis (v, 0).

use std::ops::Mul;

use nalgebra::{Matrix3, Matrix4, Matrix6, Vector3, Vector6};

use super::so3;

/// A twist (v, ω): linear part first, angular part last.
pub type Twist = Vector6<f64>;

/// A rigid transformation g = [R p; 0 1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    /// The rotation R, orthonormal with determinant 1.
    pub rotation: Matrix3<f64>,
    /// The translation p (m).
    pub translation: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    /// The identity pose.
    pub fn identity() -> Self {
        Self { rotation: Matrix3::identity(), translation: Vector3::zeros() }
    }

    /// The pose [R p; 0 1]; R is not checked.
    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self { rotation, translation }
    }

    /// A pure translation by p (m).
    pub fn from_translation(translation: Vector3<f64>) -> Self {
        Self { rotation: Matrix3::identity(), translation }
    }

    /// The pose of a homogeneous 4×4 matrix; the bottom row is not read.
    pub fn from_matrix(m: &Matrix4<f64>) -> Self {
        Self { rotation: m.fixed_view::<3, 3>(0, 0).into_owned(), translation: m.fixed_view::<3, 1>(0, 3).into_owned() }
    }

    /// The homogeneous 4×4 matrix [R p; 0 1].
    pub fn to_matrix(&self) -> Matrix4<f64> {
        let mut m = Matrix4::identity();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rotation);
        m.fixed_view_mut::<3, 1>(0, 3).copy_from(&self.translation);
        m
    }

    /// g⁻¹ = [Rᵀ −Rᵀp; 0 1].
    pub fn inverse(&self) -> Self {
        let rt = self.rotation.transpose();
        Self { rotation: rt, translation: -(rt * self.translation) }
    }

    /// g · p for a point p.
    pub fn transform_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * p + self.translation
    }

    /// exp(ξ̂) for any twist ξ (not necessarily unit).
    pub fn exp(xi: &Twist) -> Self {
        let v = xi.fixed_rows::<3>(0).into_owned();
        let w = xi.fixed_rows::<3>(3).into_owned();
        let theta2 = w.norm_squared();
        // b = (1 − cos θ)/θ² in the form without cancellation; c = (θ − sin θ)/θ³
        // by its series for small θ, where the difference cancels.
        let theta = theta2.sqrt();
        let half = 0.5 * theta;
        let b = if theta2 < 1e-12 { 0.5 - theta2 / 24.0 } else { 0.5 * (libm::sin(half) / half).powi(2) };
        let c = if theta2 < 1e-4 {
            1.0 / 6.0 - theta2 / 120.0 + theta2 * theta2 / 5040.0
        } else {
            (theta - libm::sin(theta)) / (theta2 * theta)
        };
        let k = so3::hat(&w);
        // Left Jacobian of SO(3): V = I + b ŵ + c ŵ², so p = V v.
        let jl = Matrix3::identity() + k * b + k * k * c;
        Self { rotation: so3::exp(&w), translation: jl * v }
    }

    /// exp(ξ̂ θ) for a joint twist: |ω| = 1 (revolute) or ω = 0 with |v| = 1
    /// (prismatic). Cheaper than [`Se3::exp`] and exact for those.
    pub fn exp_joint(xi: &Twist, theta: f64) -> Self {
        let v = xi.fixed_rows::<3>(0).into_owned();
        let w = xi.fixed_rows::<3>(3).into_owned();
        if w.norm_squared() == 0.0 {
            return Self::from_translation(v * theta);
        }
        let r = so3::exp(&(w * theta));
        // Murray–Li–Sastry (2.36): p = (I − R)(ω × v) + ω ωᵀ v θ.
        let p = (Matrix3::identity() - r) * w.cross(&v) + w * (w.dot(&v) * theta);
        Self { rotation: r, translation: p }
    }

    /// The twist ξ with exp(ξ̂) = g and |ω| ≤ π.
    pub fn log(&self) -> Twist {
        let w = so3::log(&self.rotation);
        let theta2 = w.norm_squared();
        let k = so3::hat(&w);
        // Inverse of the left Jacobian: V⁻¹ = I − ½ ŵ + d ŵ².
        // d = (1 − (θ/2) cot(θ/2))/θ² cancels badly for small θ: use its
        // series there (truncation error below 1e-16 for θ < 0.1).
        let d = if theta2 < 1e-2 {
            1.0 / 12.0 + theta2 * (1.0 / 720.0 + theta2 * (1.0 / 30240.0 + theta2 / 1209600.0))
        } else {
            let theta = theta2.sqrt();
            (1.0 - theta * libm::sin(theta) / (2.0 * (1.0 - libm::cos(theta)))) / theta2
        };
        let vinv = Matrix3::identity() - k * 0.5 + k * k * d;
        let v = vinv * self.translation;
        Twist::new(v.x, v.y, v.z, w.x, w.y, w.z)
    }

    /// Ad_g, which maps a twist in body coordinates of g to space coordinates.
    pub fn adjoint(&self) -> Matrix6<f64> {
        adjoint(self)
    }

    /// Ad_g ξ without forming the 6×6 matrix.
    pub fn act_twist(&self, xi: &Twist) -> Twist {
        let v = xi.fixed_rows::<3>(0);
        let w = xi.fixed_rows::<3>(3);
        let rw = self.rotation * w;
        let rv = self.rotation * v + self.translation.cross(&rw);
        Twist::new(rv.x, rv.y, rv.z, rw.x, rw.y, rw.z)
    }
}

impl Mul for Se3 {
    type Output = Se3;
    fn mul(self, rhs: Se3) -> Se3 {
        Se3 { rotation: self.rotation * rhs.rotation, translation: self.rotation * rhs.translation + self.translation }
    }
}

/// Ad_g = [R p̂R; 0 R] for twists ordered (v, ω).
pub fn adjoint(g: &Se3) -> Matrix6<f64> {
    let mut a = Matrix6::zeros();
    let r = g.rotation;
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&r);
    a.fixed_view_mut::<3, 3>(3, 3).copy_from(&r);
    a.fixed_view_mut::<3, 3>(0, 3).copy_from(&(so3::hat(&g.translation) * r));
    a
}

/// ad_ξ = [ω̂ v̂; 0 ω̂], so that ad_a b = [a, b].
pub fn ad(xi: &Twist) -> Matrix6<f64> {
    let v = so3::hat(&xi.fixed_rows::<3>(0).into_owned());
    let w = so3::hat(&xi.fixed_rows::<3>(3).into_owned());
    let mut a = Matrix6::zeros();
    a.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    a.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
    a.fixed_view_mut::<3, 3>(0, 3).copy_from(&v);
    a
}

/// The Lie bracket [a, b] = (ω_a × v_b − ω_b × v_a, ω_a × ω_b).
pub fn bracket(a: &Twist, b: &Twist) -> Twist {
    let (va, wa) = (a.fixed_rows::<3>(0), a.fixed_rows::<3>(3));
    let (vb, wb) = (b.fixed_rows::<3>(0), b.fixed_rows::<3>(3));
    let v = wa.cross(&vb) - wb.cross(&va);
    let w = wa.cross(&wb);
    Twist::new(v.x, v.y, v.z, w.x, w.y, w.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn twist(a: [f64; 6]) -> Twist {
        Twist::from_row_slice(&a)
    }

    #[test]
    fn log_inverts_exp() {
        for xi in [
            twist([0.1, -0.2, 0.3, 0.0, 0.0, 0.0]),
            twist([0.1, -0.2, 0.3, 1e-8, 0.0, 0.0]),
            twist([0.3, -0.5, 0.8, 0.0, 0.6e-6, 0.8e-6]),
            twist([0.3, -0.5, 0.8, 0.0, 0.6e-4, 0.8e-4]),
            twist([0.3, -0.5, 0.8, 0.0, 0.6e-2, 0.8e-2]),
            twist([0.3, -0.5, 0.8, 0.0, 0.06, 0.08]),
            twist([0.3, -0.5, 0.8, 0.0, 0.07, 0.08]),
            twist([0.4, 0.5, -0.6, 0.7, -1.1, 0.9]),
            twist([1.0, 2.0, 3.0, 0.0, 0.0, 3.1]),
        ] {
            // Relative to |ξ|: small rotations with a long translation are where
            // the series matters.
            let err = (Se3::exp(&xi).log() - xi).norm();
            assert!(err <= 1e-13 * xi.norm(), "error {err:e} at {xi}");
        }
    }

    /// Σ (−1)ⁿ θ²ⁿ/(2n + k)!: b = (1 − cos θ)/θ² for k = 2, c = (θ − sin θ)/θ³
    /// for k = 3, summed far past where `exp` switches to its own series.
    fn series(theta2: f64, k: u32) -> f64 {
        let mut term = 1.0 / (1..=k).map(f64::from).product::<f64>();
        let mut sum = 0.0;
        for n in 0..12 {
            sum += term;
            term *= -theta2 / f64::from((2 * n + k + 1) * (2 * n + k + 2));
        }
        sum
    }

    /// d = (1 − (θ/2) cot(θ/2))/θ² = Σ |B₂ₙ| θ²ⁿ⁻²/(2n)!, from the Bernoulli
    /// numbers B₂ … B₁₄.
    fn inverse_jacobian_d(theta2: f64) -> f64 {
        let bernoulli = [1.0 / 6.0, 1.0 / 30.0, 1.0 / 42.0, 1.0 / 30.0, 5.0 / 66.0, 691.0 / 2730.0, 7.0 / 6.0];
        let (mut sum, mut factorial, mut power) = (0.0, 1.0, 1.0);
        for (i, b) in bernoulli.iter().enumerate() {
            let n = 2 * i as u32 + 2;
            factorial *= f64::from((n - 1) * n);
            sum += b * power / factorial;
            power *= theta2;
        }
        sum
    }

    #[track_caller]
    fn assert_relative(got: f64, want: f64, tol: f64, what: &str) {
        assert!((got - want).abs() <= tol * want.abs(), "{what}: {got:e} against {want:e}");
    }

    #[test]
    fn exp_and_log_keep_the_small_terms_of_the_left_jacobian() {
        // With v = (1, 0, 0) and ω = (a, a, 0), |ω| = θ: exp's translation
        // V v has p_z = −b a and p_y = c a² alone, and log's V⁻¹ p of p =
        // (1, 0, 0) has v_y = d a² alone, so each is compared relative to
        // itself. Where a formula of the code cancels (c above θ² = 1e-4, d
        // above 1e-2) it keeps fewer digits, but of terms of size θ².
        for theta in [1e-7, 9.9e-7, 1.01e-6, 1e-3, 9.9e-3, 1.01e-2, 0.0999, 0.1001, 0.3] {
            let (t2, a) = (theta * theta, theta / std::f64::consts::SQRT_2);
            let g = Se3::exp(&twist([1.0, 0.0, 0.0, a, a, 0.0]));
            assert_relative(g.translation.z, -series(t2, 2) * a, 1e-14, &format!("b at θ = {theta}"));
            let tol = if t2 < 1e-4 { 1e-14 } else { 1e-10 };
            assert_relative(g.translation.y, series(t2, 3) * a * a, tol, &format!("c at θ = {theta}"));
            let h = Se3::new(so3::exp(&Vector3::new(a, a, 0.0)), Vector3::x());
            let tol = if t2 < 1e-2 { 1e-14 } else { 1e-10 };
            assert_relative(h.log()[1], inverse_jacobian_d(t2) * a * a, tol, &format!("d at θ = {theta}"));
        }
    }

    #[test]
    fn a_pose_survives_its_matrix() {
        let g = Se3::exp(&twist([0.3, -0.1, 0.2, 0.5, 0.2, -0.4]));
        assert_eq!(Se3::from_matrix(&g.to_matrix()), g);
        assert_eq!(g.to_matrix().fixed_view::<1, 4>(3, 0), Matrix4::identity().fixed_view::<1, 4>(3, 0));
    }

    #[test]
    fn joint_exp_matches_general_exp_for_a_screw_with_pitch() {
        // Murray–Li–Sastry (2.36) holds for any |ω| = 1; a pitch h adds h ω θ.
        let w = Vector3::new(0.0, 0.6, 0.8);
        let v = -w.cross(&Vector3::new(0.3, -1.0, 2.0)) + w * 0.25;
        let xi = twist([v.x, v.y, v.z, w.x, w.y, w.z]);
        let (a, b) = (Se3::exp_joint(&xi, 0.7), Se3::exp(&(xi * 0.7)));
        assert_relative_eq!(a.to_matrix(), b.to_matrix(), epsilon = 1e-12);
    }

    #[test]
    fn joint_exp_matches_general_exp() {
        let w = Vector3::new(0.0, 0.6, 0.8);
        let q = Vector3::new(0.3, -1.0, 2.0);
        let v = -w.cross(&q);
        let xi = twist([v.x, v.y, v.z, w.x, w.y, w.z]);
        let a = Se3::exp_joint(&xi, 0.7);
        let b = Se3::exp(&(xi * 0.7));
        assert_relative_eq!(a.to_matrix(), b.to_matrix(), epsilon = 1e-12);
        // A revolute joint leaves its axis point where it is.
        assert_relative_eq!(a.transform_point(&q), q, epsilon = 1e-12);
    }

    #[test]
    fn adjoint_matches_conjugation_and_bracket_matches_ad() {
        let g = Se3::exp(&twist([0.3, -0.1, 0.2, 0.5, 0.2, -0.4]));
        let xi = twist([0.7, 0.1, -0.3, 0.2, 0.9, 0.4]);
        // Ad_g ξ = (g ξ̂ g⁻¹)∨, checked through exp: g exp(ξ̂) g⁻¹ = exp(Ad_g ξ).
        let lhs = g * Se3::exp(&xi) * g.inverse();
        let rhs = Se3::exp(&(g.adjoint() * xi));
        assert_relative_eq!(lhs.to_matrix(), rhs.to_matrix(), epsilon = 1e-12);
        assert_relative_eq!(g.act_twist(&xi), g.adjoint() * xi, epsilon = 1e-12);
        let eta = twist([0.1, 0.2, 0.3, -0.3, 0.1, 0.5]);
        assert_relative_eq!(ad(&xi) * eta, bracket(&xi, &eta), epsilon = 1e-14);
    }
}
