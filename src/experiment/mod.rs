//! Experiment runs from problem files: play a scenario with a resolver,
//! record every step, and write the trajectory and its metrics; sweeps run
//! a grid of such cases.

mod animation;
pub mod bench;
pub mod campaign;
mod compare;
mod error;
mod metrics;
mod output;
mod play;
mod plots;
mod replot;
mod runner;
mod skeleton;
mod snapshots;
mod sweep;
mod table;

pub use animation::animation;
pub use compare::{compare, default_variants, markdown, VariantRun};
pub use error::{CampaignError, CompareError, PrepareError, SweepError};
pub use metrics::{FrameMetrics, Metrics, Violations};
pub use output::write_run;
pub use play::{prepare, Prepared};
pub use replot::{read_trajectory, replot, Recorded};
pub use runner::{
    run_scenario, run_scenario_switching, run_scenario_with, FreeSpan, ResolverFactory, RunLog, StepRecord,
};
pub use snapshots::snapshots;
pub use sweep::{index, run_sweep, Case, Index, Sweep, SweepOptions, SweepOutcome};
