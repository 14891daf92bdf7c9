//! Rigid-body maths on SO(3) and SE(3), with twists ordered (v, ω) as in the
//! seed paper.
//!
//! nalgebra's fixed-size types carry everything here: 3×3 rotations, 6-vectors
//! for twists and 6×6 adjoints. Rotations are kept as matrices (not
//! quaternions) so that a product of exponentials is the exact formula.
//!
//! The step's trigonometry (here, in the wrist's subproblem and the face's
//! Givens rotations) is the `libm` crate's, compiled with this code, not the
//! platform's: glibc's FMA builds of sin and atan2 are AVX code, and each
//! call into them from this SSE code, after glibc's AVX-512 memset has left
//! the vector registers' upper halves in use, costs a state transition each
//! way. On an AVX-512 Xeon that made a 64-joint step 2.5× slower. The same
//! code also gives the same bits on every platform.

pub mod se3;
pub mod so3;

pub use se3::{ad, adjoint, bracket, Se3, Twist};
