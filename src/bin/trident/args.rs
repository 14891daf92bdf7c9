//! The command line's arguments: the commands, their options and examples.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use trident::experiment::bench::Clock;
use trident::problem::resolver::ResolverKind;
use trident::InputLimits;

#[derive(Parser)]
#[command(name = "trident", version, about = "Redundancy resolution for tree-structured manipulators",
          after_help = EXAMPLE_TRIDENT)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// The largest problem file, include, URDF or MJCF read, in MiB.
    #[arg(long, global = true, default_value_t = InputLimits::default().file_bytes / trident::problem::input::MIB,
          value_parser = clap::value_parser!(u64).range(1..=1 << 20))]
    pub max_file_mib: u64,
}

#[derive(Subcommand)]
pub enum Command {
    /// List the joints (in q order) and frames of a problem's robot.
    #[command(after_help = EXAMPLE_JOINTS)]
    Joints {
        problem: PathBuf,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Poses and spatial Jacobians of frames at q.
    #[command(after_help = EXAMPLE_FK)]
    Fk {
        problem: PathBuf,
        /// Joint positions, comma-separated, in joint order.
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// A frame (for a URDF, any link; for an MJCF, any body or site) to
        /// print; repeatable. Default: every frame of a problem file, the leaf
        /// links of a URDF, the sites (else the leaf bodies) of an MJCF.
        #[arg(long = "frame")]
        frames: Vec<String>,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// The collision bodies placed at q (link shapes, a URDF's or MJCF's
    /// collision primitives, obstacles), the watched pairs and their distances, and
    /// what the import skipped (meshes).
    #[command(after_help = EXAMPLE_BODIES)]
    Bodies {
        problem: PathBuf,
        /// Joint positions, comma-separated, in joint order. Default: zero.
        #[arg(long, allow_hyphen_values = true)]
        q: Option<String>,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Position inverse kinematics: q at which frames reach target poses.
    #[command(after_help = EXAMPLE_IK)]
    Ik {
        problem: PathBuf,
        /// FRAME=16 numbers of the 4x4 pose, row-major; repeatable. Default:
        /// the problem's [start] poses.
        #[arg(long = "target", allow_hyphen_values = true)]
        targets: Vec<String>,
        /// Seed configuration. Default: the problem's start.seed, else zero.
        #[arg(long, allow_hyphen_values = true)]
        q: Option<String>,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// Play the problem's [scenario] and write trajectory.csv, plots and
    /// summary.json; with a [sweep], every case not yet complete, then sweep.csv.
    #[command(after_help = EXAMPLE_RUN)]
    Run {
        problem: PathBuf,
        /// Output folder. Default: runs/<problem name>.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Sweep: run only every N-th case, starting at the K-th (1 ≤ K ≤ N).
        #[arg(long, value_name = "K/N", value_parser = parse_shard)]
        shard: Option<(usize, usize)>,
        /// Sweep: cases run at once. Default: one per core.
        #[arg(long, value_parser = clap::value_parser!(u16).range(1..))]
        jobs: Option<u16>,
    },
    /// Rebuild DIR/sweep.csv from the complete case folders in DIR.
    #[command(after_help = EXAMPLE_INDEX)]
    Index {
        /// A sweep's folder, as `trident run SWEEP --out DIR` writes it.
        dir: PathBuf,
    },
    /// Redraw the plots of a run (joints, tracking, manipulability, torque,
    /// clearance .svg), its snapshots and its animation.html from
    /// RUN_DIR/trajectory.csv, without rerunning it; the robot, its obstacles and the safety distance come
    /// from the problem that RUN_DIR/summary.json names, or --problem.
    #[command(after_help = EXAMPLE_PLOT)]
    Plot {
        run_dir: PathBuf,
        /// The run's problem file. Default: the one summary.json names.
        #[arg(long)]
        problem: Option<PathBuf>,
    },
    /// Play the problem's [scenario] once per [[compare]] variant (default:
    /// the paper's two methods and the QP with each goal ranked first) and
    /// print one table; writes compare.md, compare.csv, overlaid plots and
    /// each variant's run.
    #[command(after_help = EXAMPLE_COMPARE)]
    Compare {
        problem: PathBuf,
        /// Output folder. Default: runs/<problem name>.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Mass matrix, bias and gravity torques at q, q̇.
    #[command(after_help = EXAMPLE_DYN)]
    Dyn {
        problem: PathBuf,
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// Joint velocities; default zero.
        #[arg(long, allow_hyphen_values = true)]
        qd: Option<String>,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// One velocity step of a resolver.
    #[command(after_help = EXAMPLE_STEP)]
    Step {
        problem: PathBuf,
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// FRAME=6 numbers of a spatial twist (v, ω); repeatable.
        #[arg(long = "twist", allow_hyphen_values = true)]
        twists: Vec<String>,
        /// FRAME=16 numbers of the current target pose (row-major); repeatable.
        /// Adds pose feedback; the wrist resolver needs it.
        #[arg(long = "target", allow_hyphen_values = true)]
        targets: Vec<String>,
        /// Default: the problem's [resolver] kind, else unified.
        #[arg(long, value_enum)]
        resolver: Option<ResolverKind>,
        /// Joint velocities of the previous step (for acceleration bounds and
        /// torque); default zero.
        #[arg(long, allow_hyphen_values = true)]
        qd: Option<String>,
        /// Control period (s).
        #[arg(long, default_value = "0.01", allow_hyphen_values = true)]
        dt: String,
        /// A URDF's moving joints in q order, comma-separated (default: depth first).
        #[arg(long, value_name = "J1,J2,...")]
        joint_order: Option<String>,
        #[arg(long)]
        json: bool,
    },
    /// A closed-loop campaign against the QP resolver: random scenarios near
    /// the limits on each robot (random goals below its levels, faults,
    /// wandering targets), every hard constraint checked after every step,
    /// and the step times. Exits 1 if a step failed or broke a constraint
    /// beyond 1e-9 outside a conflict it reported.
    #[command(after_help = EXAMPLE_CAMPAIGN)]
    Campaign {
        /// Problem files, and synthetic trees as tree:JOINTSxEFFECTORS.
        /// Default: problems/trinal16.toml, problems/cabinet_compare.toml,
        /// problems/carry.toml, tree:32x4 and tree:64x8.
        robots: Vec<String>,
        /// Scenarios per robot.
        #[arg(long, default_value_t = 100)]
        scenarios: usize,
        /// Steps per scenario.
        #[arg(long, default_value_t = 200)]
        steps: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// What a step's time is: wall-clock, or the thread's CPU time.
        #[arg(long, value_enum, default_value = "wall")]
        clock: Clock,
        #[arg(long)]
        json: bool,
    },
    /// Time the QP step on synthetic trees (a trunk and a branch per end
    /// effector) of each size: median and p99 per step, and the fitted
    /// exponent of the time in the number of joints. With --workloads, every
    /// resolver on the seed robot instead, free and with limits binding.
    #[command(after_help = EXAMPLE_BENCH_SCALING)]
    BenchScaling {
        /// Joint counts, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "16,32,64,128")]
        joints: Vec<usize>,
        /// End-effector counts, comma-separated.
        #[arg(long, value_delimiter = ',', default_value = "2,4,8,16")]
        effectors: Vec<usize>,
        /// Steps timed per case, after the warm-up.
        #[arg(long, default_value_t = 2000)]
        steps: usize,
        /// Steps run before timing starts.
        #[arg(long, default_value_t = 200)]
        warmup: usize,
        /// Time the seed robot's workloads instead of the synthetic trees.
        #[arg(long)]
        workloads: bool,
        /// What a step's time is: wall-clock, or the thread's CPU time
        /// (which leaves out the time other processes held the core).
        #[arg(long, value_enum, default_value = "wall")]
        clock: Clock,
        #[arg(long)]
        json: bool,
    },
}

// Examples for each command's --help, on the files in the repository's
// problems/ folder (run from its root). tests/cli_guide.rs runs the quick ones.
pub const EXAMPLE_TRIDENT: &str = "\
Examples (from the repository's root):
  trident joints problems/trinal16.toml      the seed robot's joints and frames
  trident ik problems/trinal16.toml          q at the paper's initial poses
  trident run problems/cabinet.toml          the paper's task; writes runs/cabinet/
  trident fk --help                          each command's options and an example";
pub const EXAMPLE_JOINTS: &str = "\
Examples:
  trident joints problems/trinal16.toml
  trident joints problems/trinal16.urdf --json";
pub const EXAMPLE_FK: &str = "\
Example: E2's pose and spatial Jacobian at the file's start.seed
  trident fk problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 --frame E2";
pub const EXAMPLE_BODIES: &str = "\
Example: the dual arm's collision primitives at zero, its watched pairs, the mesh it skips
  trident bodies tests/urdf/dual_arm.urdf";
pub const EXAMPLE_IK: &str = "\
Examples:
  trident ik problems/trinal16.toml      the file's [start] poses from its start.seed
  trident ik problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 \\
    --target E2=1,0,0,0,0,0.5,0.8660254037844386,0.76,0,-0.8660254037844386,0.5,1.66,0,0,0,1";
pub const EXAMPLE_RUN: &str = "\
Examples:
  trident run problems/cabinet.toml      the paper's task; writes runs/cabinet/
  trident run problems/cabinet_fault_sweep.toml --out runs/faults --shard 1/4
                                         a quarter of a sweep's cases (then trident index runs/faults)";
pub const EXAMPLE_INDEX: &str = "\
Example: after the shards of a sweep, all writing into runs/faults
  trident run problems/cabinet_fault_sweep.toml --out runs/faults --shard 1/2
  trident run problems/cabinet_fault_sweep.toml --out runs/faults --shard 2/2
  trident index runs/faults";
pub const EXAMPLE_PLOT: &str = "\
Example: the paper's task, then its figures drawn again from its trajectory.csv
  trident run problems/cabinet.toml --out runs/cabinet
  trident plot runs/cabinet";
pub const EXAMPLE_COMPARE: &str = "\
Example: the paper's task with the variants of the file's [[compare]]
  trident compare problems/cabinet_compare.toml --out runs/compare";
pub const EXAMPLE_DYN: &str = "\
Example: at the file's start.seed, every joint moving at 0.1
  trident dyn problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 \\
    --qd 0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1,0.1";
pub const EXAMPLE_STEP: &str = "\
Examples: E2 moving at 1 cm/s along x and turning at 0.1 rad/s about z, E3 held
  trident step problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 \\
    --twist E2=0.01,0,0,0,0,0.1 --twist E3=0,0,0,0,0,0 --resolver unified
The QP from rest is degraded: an acceleration bound a lets a joint gain only a·dt of
speed in one step. Give the previous step's --qd (moving already), or a smaller twist:
  trident step problems/trinal16.toml --q 0,0,0,0,0,0,0,0,1.57,-1,-1.57,0,0,-1.57,1,1.57 \\
    --twist E2=0.001,0,0,0,0,0.01 --twist E3=0,0,0,0,0,0 --resolver qp";
pub const EXAMPLE_CAMPAIGN: &str = "\
Example: 10 random scenarios of 100 steps on the seed robot and a 16-joint tree
  trident campaign problems/trinal16.toml tree:16x2 --scenarios 10 --steps 100";
pub const EXAMPLE_BENCH_SCALING: &str = "\
Examples:
  trident bench-scaling --joints 16,32 --effectors 2 --steps 500
  trident bench-scaling --workloads --clock cpu";

/// `K/N` with 1 ≤ K ≤ N.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let bad = || format!("`{s}` is not K/N with 1 ≤ K ≤ N");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.trim().parse().map_err(|_| bad())?, n.trim().parse().map_err(|_| bad())?);
    if (1..=n).contains(&k) {
        Ok((k, n))
    } else {
        Err(bad())
    }
}
