//! Experiment runs from problem files: play a scenario with a resolver,
//! record every step, and write the trajectory and its metrics.
//!
//! Not yet here (issue 4): sweeps, shards and resuming; see the README.

mod animation;
mod metrics;
mod output;
mod plots;
mod runner;
mod snapshots;

pub use animation::animation;
pub use metrics::{FrameMetrics, Metrics, Violations};
pub use output::write_run;
pub use runner::{run_scenario, RunLog, StepRecord};
pub use snapshots::snapshots;
