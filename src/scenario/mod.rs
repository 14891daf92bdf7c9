//! Scenario targets: timed poses and twists per frame, chained from
//! primitive motions with continuous time scaling.
//!
//! Every primitive is a constant screw ξ (spatial, (v, ω)) swept with a
//! scaling s(t) from 0 to 1: g(t) = exp(ξ̂ s(t)) g_start, so the spatial twist
//! is V(t) = ξ ṡ(t) and its rate ξ s̈(t). A straight line is a pure
//! translation, an arc a rotation about an axis line, a screw motion both at
//! once, a move to a pose the screw log(g_end g_start⁻¹). Segments chain: each
//! starts where the previous one ended, so poses are continuous, and with
//! quintic scaling so are twists and twist rates.

mod phases;
mod primitives;
mod scaling;
pub mod spec;

pub use phases::Switch;
pub use primitives::{Motion, Segment, Trajectory};
pub use scaling::TimeScaling;
pub use spec::{Fault, FaultMode, Grasp, Scenario, ScenarioSpec};
