//! The trident command line. Exit status: 0 on success, 1 when a step failed
//! or the IK did not converge (the result is still printed), 2 on bad input
//! or output that cannot be written, with one line on standard error saying
//! what is wrong. A closed standard output (a reader that has gone, as with
//! `| head`) is not an error: printing stops quietly, the command finishes
//! what it writes to files, and the status is what it would have been.

#[macro_use]
mod output;
mod args;
mod bench;
mod input;
mod inspect;
mod runs;
mod step;

use std::io::{self, Write};
use std::path::Path;
use std::process::ExitCode;

use clap::Parser;

use trident::experiment::{Sweep, SweepOptions};
use trident::{load_problem_with, InputLimits};

use crate::args::{Cli, Command};
use crate::bench::{bench_scaling, bench_size, bench_workloads, campaign, CampaignSize};
use crate::input::{load, parse_numbers};
use crate::inspect::{bodies, dynamics, fk, ik, joints};
use crate::output::{complain, Bad, Output};
use crate::runs::{compare, default_out, index, plot, run_problem, run_sweep_cli};
use crate::step::{step, StepInput};

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            let _ = e.print(); // --help, --version
            return ExitCode::SUCCESS;
        }
        Err(e) if e.kind() == clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            // `trident` alone: the usage and the commands, not an error line.
            let _ = write!(io::stderr().lock(), "{}", e.render());
            return ExitCode::from(2);
        }
        Err(e) => {
            complain(format_args!("error: {}", usage_error(&e.render().to_string(), &command_path(std::env::args()))));
            return ExitCode::from(2);
        }
    };
    let limits = InputLimits { file_bytes: cli.max_file_mib * trident::problem::input::MIB, ..InputLimits::default() };
    let mut stdout = Output::new();
    let code = match run(cli.command, &limits, &mut stdout) {
        Ok(code) => code,
        Err(Bad(msg)) => {
            complain(format_args!("error: {msg}"));
            ExitCode::from(2)
        }
    };
    match stdout.finish() {
        Some(e) => {
            complain(format_args!("error: cannot write standard output: {e}"));
            ExitCode::from(2)
        }
        None => code,
    }
}

/// clap's report of a bad command line as one line: what is wrong with the
/// arguments it names (clap puts them on the lines after the first, as in
/// `the following required arguments were not provided:` then `--q <Q>`),
/// its tips, and the usage of the command.
fn usage_error(text: &str, help: &str) -> String {
    let mut what = Vec::new();
    let mut usage = None;
    for paragraph in text.split("\n\n") {
        let paragraph = paragraph.trim();
        if let Some(u) = paragraph.strip_prefix("Usage: ") {
            usage = Some(u.split_whitespace().collect::<Vec<_>>().join(" "));
        } else if !paragraph.is_empty() && !paragraph.starts_with("For more information") {
            what.push(paragraph.lines().map(str::trim).collect::<Vec<_>>().join(" "));
        }
    }
    let what = what.join("; ");
    let what = what.strip_prefix("error: ").unwrap_or(&what);
    let what = if what.is_empty() { "bad arguments" } else { what };
    match usage {
        Some(usage) => format!("{what} (usage: {usage}; see {help} --help)"),
        None => format!("{what} (see {help} --help)"),
    }
}

/// `trident COMMAND` for the command the arguments name, else `trident`.
fn command_path(args: impl IntoIterator<Item = String>) -> String {
    use clap::CommandFactory;
    let cli = Cli::command();
    let named = args.into_iter().skip(1).find_map(|a| cli.find_subcommand(&a).map(|c| c.get_name().to_string()));
    named.map_or("trident".into(), |c| format!("trident {c}"))
}

fn run(command: Command, limits: &InputLimits, stdout: &mut Output) -> Result<ExitCode, Bad> {
    let open = |path: &Path, joint_order: Option<String>| load(path, joint_order, limits);
    match command {
        Command::Joints { problem, joint_order, json } => joints(stdout, &open(&problem, joint_order)?, json),
        Command::Fk { problem, q, frames, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            let q = parse_numbers("--q", &q, Some(p.model.nq()))?;
            let frames = match frames.len() {
                0 => p.tips.clone(),
                _ => frames.iter().map(|f| p.model.find_frame(f)).collect::<Result<_, _>>()?,
            };
            fk(stdout, &p.model, &q, &frames, json)
        }
        Command::Bodies { problem, q, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            let q = match q {
                Some(q) => parse_numbers("--q", &q, Some(p.model.nq()))?,
                None => vec![0.0; p.model.nq()],
            };
            bodies(stdout, &p, &q, json)
        }
        Command::Ik { problem, targets, q, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            ik(stdout, &p, &targets, q.as_deref(), json)
        }
        Command::Run { problem, out, shard, jobs } => {
            let p = load_problem_with(&problem, limits)?;
            let out = out.unwrap_or_else(|| default_out(&problem));
            match Sweep::load_with(&problem, limits)? {
                Some(sweep) => run_sweep_cli(stdout, &sweep, &out, SweepOptions { shard, jobs: jobs.map(usize::from) }),
                None if shard.is_some() => Err(Bad(format!("{}: --shard needs a [sweep]", problem.display()))),
                None => run_problem(stdout, &p, &out),
            }
        }
        Command::Compare { problem, out } => compare(stdout, &problem, out, limits),
        Command::Plot { run_dir, problem } => plot(stdout, &run_dir, problem, limits),
        Command::Index { dir } => index(stdout, &dir),
        Command::Dyn { problem, q, qd, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            let q = parse_numbers("--q", &q, Some(p.model.nq()))?;
            let qd = match qd {
                Some(s) => parse_numbers("--qd", &s, Some(p.model.nq()))?,
                None => vec![0.0; p.model.nq()],
            };
            dynamics(stdout, &p.model, &q, &qd, json)
        }
        Command::Step { problem, q, qd, twists, targets, resolver, dt, joint_order, json } => {
            let p = open(&problem, joint_order)?;
            let input = StepInput { q: &q, qd: qd.as_deref(), twists: &twists, poses: &targets, dt: &dt };
            step(stdout, &p, input, resolver, json)
        }
        Command::Campaign { robots, scenarios, steps, seed, clock, json } => {
            let size = CampaignSize { scenarios, steps, seed, clock };
            campaign(stdout, robots, size, limits, json)
        }
        Command::BenchScaling { joints, effectors, steps, warmup, workloads, clock, json } => {
            if steps == 0 {
                return Err(Bad("--steps must be at least 1".into()));
            }
            let largest = if workloads { 16 } else { joints.iter().copied().max().unwrap_or(0) };
            bench_size(largest, steps, warmup, limits)?;
            if workloads {
                bench_workloads(stdout, steps, warmup, clock, json)
            } else {
                bench_scaling(stdout, &joints, &effectors, steps, warmup, clock, json)
            }
        }
    }
}
