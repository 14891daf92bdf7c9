//! Why an experiment could not start or finish: each names the problem file,
//! the variant or the case at fault, and keeps the error it comes from.

use std::io;
use std::path::PathBuf;

use serde_json::Value;
use thiserror::Error;

use crate::problem::resolver::BuildError;
use crate::problem::ProblemError;
use crate::resolve::IkStatus;

/// Why a problem cannot be played ([`prepare`](super::prepare)).
#[derive(Debug, Error)]
pub enum PrepareError {
    /// The problem file has no `[scenario]` to play.
    #[error("{}: the problem has no [scenario]", file.display())]
    NoScenario {
        /// The problem file.
        file: PathBuf,
    },
    /// The IK of the start poses did not converge.
    #[error("{}: the start poses are out of reach (IK {}, residual {residual:.3e})", file.display(), status.as_str())]
    StartOutOfReach {
        /// The problem file.
        file: PathBuf,
        /// How the IK ended.
        status: IkStatus,
        /// Its largest position (m) or orientation (rad) error.
        residual: f64,
    },
    /// The resolver spec does not build a resolver for the scenario's frames.
    #[error("{}: {source}", file.display())]
    Resolver {
        /// The problem file.
        file: PathBuf,
        /// Why not.
        source: BuildError,
    },
    /// The resolver of the phase after a base switch does not build.
    #[error("{}: the phase from {at} s: {source}", file.display())]
    Phase {
        /// The problem file.
        file: PathBuf,
        /// When the phase starts, s.
        at: f64,
        /// Why not.
        source: BuildError,
    },
    /// The scenario locks or frees joints, and the resolver is not the QP.
    #[error("{}: the scenario's faults lock or free joints, which only the QP resolver can", file.display())]
    FaultsNeedQp {
        /// The problem file.
        file: PathBuf,
    },
}

/// Why a comparison could not run ([`compare`](super::compare)).
#[derive(Debug, Error)]
pub enum CompareError {
    /// The problem file has no `[scenario]`.
    #[error("{}: the problem has no [scenario], which compare plays once per variant", file.display())]
    NoScenario {
        /// The problem file.
        file: PathBuf,
    },
    /// A variant's name gives no folder name.
    #[error("{}: variant `{variant}` has no letter or digit to name its folder", file.display())]
    Unnamed {
        /// The problem file.
        file: PathBuf,
        /// The variant's name.
        variant: String,
    },
    /// Two variants would write one folder.
    #[error("{}: variants `{first}` and `{second}` would both write the folder `{folder}`; rename one", file.display())]
    SameFolder {
        /// The problem file.
        file: PathBuf,
        /// The earlier variant.
        first: String,
        /// The later one.
        second: String,
        /// The folder both names give.
        folder: String,
    },
    /// A variant cannot be played.
    #[error("variant `{variant}`: {source}")]
    Variant {
        /// The variant's name.
        variant: String,
        /// Why not.
        source: Box<PrepareError>,
    },
    /// A run's files or the comparison's could not be written.
    #[error("cannot write the comparison: {0}")]
    Write(#[source] io::Error),
}

/// Why a sweep could not run ([`run_sweep`](super::run_sweep)); a case
/// that fails while running is reported in its outcome instead.
#[derive(Debug, Error)]
pub enum SweepError {
    /// `--shard K/N` with K outside 1..=N.
    #[error("shard {k}/{n}: K must be between 1 and N")]
    Shard {
        /// The shard asked for.
        k: usize,
        /// The number of shards.
        n: usize,
    },
    /// A case's problem does not load (its parameter values make it invalid).
    #[error(transparent)]
    Problem(#[from] ProblemError),
    /// A case's problem cannot be played.
    #[error("case {index} ({params}): {source}")]
    Case {
        /// The case's number.
        index: usize,
        /// Its parameter values.
        params: Value,
        /// Why not.
        source: Box<PrepareError>,
    },
    /// The sweep folder cannot be created.
    #[error("cannot create the sweep folder {}: {source}", path.display())]
    CreateFolder {
        /// The folder.
        path: PathBuf,
        /// Why not.
        source: io::Error,
    },
    /// No file can be made in the sweep folder.
    #[error("cannot write in the sweep folder {}: {source}", path.display())]
    NotWritable {
        /// The folder.
        path: PathBuf,
        /// Why not.
        source: io::Error,
    },
    /// A case folder, or an entry in it, is a symbolic link, which could lead
    /// the sweep to write outside its folder.
    #[error("{} is a symbolic link; a sweep writes only inside its folder", path.display())]
    Link {
        /// The link.
        path: PathBuf,
    },
    /// Where a case folder belongs there is something else.
    #[error("{} is a {kind}, where the sweep keeps a case folder", path.display())]
    NotAFolder {
        /// The path.
        path: PathBuf,
        /// What it is (a file, a device, ...).
        kind: &'static str,
    },
    /// A case folder cannot be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The case folder.
        path: PathBuf,
        /// Why not.
        source: io::Error,
    },
    /// A case folder holds a case of another sweep, which this one would
    /// overwrite.
    #[error("{} holds another sweep's case ({params}); give another --out", path.display())]
    AnotherSweep {
        /// The case folder.
        path: PathBuf,
        /// The other case's parameter values.
        params: Value,
    },
    /// The worker threads could not be started.
    #[error("cannot start the sweep's threads: {0}")]
    Threads(#[from] rayon::ThreadPoolBuildError),
    /// The index of the complete cases could not be written.
    #[error("cannot write the index: {0}")]
    Index(#[source] io::Error),
}

/// Why a campaign robot or scenario could not be set up
/// ([`campaign`](super::campaign)).
#[derive(Debug, Error)]
pub enum CampaignError {
    /// The IK of the problem's start poses did not converge
    /// ([`PrepareError::StartOutOfReach`]).
    #[error(transparent)]
    Start(#[from] PrepareError),
    /// A random scenario's QP does not build from the robot's spec.
    #[error(transparent)]
    Qp(#[from] BuildError),
}
