//! Rigid-body maths on SO(3) and SE(3), with twists ordered (v, ω) as in the
//! seed paper.
//!
//! nalgebra's fixed-size types carry everything here: 3×3 rotations, 6-vectors
//! for twists and 6×6 adjoints. Rotations are kept as matrices (not
//! quaternions) so that a product of exponentials is the exact formula.

pub mod se3;
pub mod so3;

pub use se3::{ad, adjoint, bracket, Se3, Twist};
