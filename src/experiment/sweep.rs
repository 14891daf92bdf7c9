//! Sweeps: a grid over a problem file's own keys, one case folder per point,
//! run in parallel, resumable and shardable, with `sweep.csv` indexing every
//! complete case.
//!
//! ```toml
//! [sweep]                                  # keys are dotted paths, quoted
//! "scenario.dt" = [0.01, 0.005]
//! "resolver.gain" = [10.0, 50.0]
//! "resolver.locked" = [[], ["J5"], ["J12"]]
//! "resolver.level[1].tasks" = [["torque"], ["manipulability"]]
//! ```
//! A case is the file with those keys set, as if written there (`name[k]`
//! enters the k-th entry of a list). The table a key starts in must be
//! written in this file, not only in one it includes.
//! Cases are numbered with the last key varying fastest. A case folder is
//! complete when its `summary.json` exists, because that file is written last.
//!
//! A sweep writes only inside its folder: a case folder or file that is a
//! symbolic link is refused before anything runs, not followed, and the
//! index reads none.

use std::collections::{BTreeMap, HashMap};
use std::fs::OpenOptions;
use std::io;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde::Deserialize;
use serde_json::{json, Map, Value as Json};
use toml::{Spanned, Value};

use super::error::SweepError;
use super::output::{naming, temporary_beside, write_atomically, write_run};
use super::play::prepare;
use super::table;
use crate::problem::input::InputLimits;
use crate::problem::{error_at, parse_problem_with, read_problem_text, Problem, ProblemError};

/// Grids larger than this are almost surely a mistake in the file.
const MAX_CASES: usize = 100_000;

/// The sweep a problem file declares.
#[derive(Clone, Debug)]
pub struct Sweep {
    path: PathBuf,
    src: String,
    /// The file without its `[sweep]` table.
    base: toml::Table,
    keys: Vec<SweepKey>,
    /// What each case's problem may read and build.
    limits: InputLimits,
}

#[derive(Clone, Debug)]
struct SweepKey {
    path: String,
    values: Vec<Value>,
    /// Where the key is written, for errors.
    offset: usize,
}

/// One point of the grid: its number and the value of every key.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// The case's number, from 0, the last key varying fastest; its folder
    /// is `case-NNN`.
    pub index: usize,
    /// Each key's dotted path (`resolver.gain`) and its value in this case,
    /// in the order the keys are written in `[sweep]`.
    pub params: Vec<(String, Value)>,
}

impl Case {
    /// The parameters as JSON, as `summary.json` records them.
    pub fn params_json(&self) -> Json {
        Json::Object(self.params.iter().map(|(k, v)| (k.clone(), to_json(v))).collect())
    }
}

#[derive(Deserialize)]
struct SweepOnly {
    sweep: Option<Spanned<BTreeMap<String, Spanned<Value>>>>,
}

impl Sweep {
    /// The sweep of the problem file at `path`, or `None` if it has none.
    pub fn load(path: &Path) -> Result<Option<Sweep>, ProblemError> {
        Self::load_with(path, &InputLimits::default())
    }

    /// [`Sweep::load`], each case within `limits`.
    pub fn load_with(path: &Path, limits: &InputLimits) -> Result<Option<Sweep>, ProblemError> {
        Self::parse_with(&read_problem_text(path, limits)?, path, limits)
    }

    /// The sweep in `src`, the text of `path`. The file must be a valid
    /// problem on its own, and every case must be one too.
    pub fn parse(src: &str, path: &Path) -> Result<Option<Sweep>, ProblemError> {
        Self::parse_with(src, path, &InputLimits::default())
    }

    /// [`Sweep::parse`], each case within `limits`.
    pub fn parse_with(src: &str, path: &Path, limits: &InputLimits) -> Result<Option<Sweep>, ProblemError> {
        parse_problem_with(src, path, limits)?;
        let fail = |offset: usize, field: String, message: String| error_at(path, src, offset, field, message);
        let only: SweepOnly = toml::from_str(src).map_err(|e| fail(0, "sweep".into(), e.message().to_string()))?;
        let Some(table) = only.sweep else { return Ok(None) };
        let table_offset = table.span().start;
        let mut keys = Vec::new();
        for (path, values) in table.into_inner() {
            let offset = values.span().start;
            let field = format!("sweep.\"{path}\"");
            let values = match values.into_inner() {
                Value::Array(v) if !v.is_empty() => v,
                Value::Table(_) => {
                    let msg = format!("write the key as one quoted path: \"{path}.…\" = [values]");
                    return Err(fail(offset, field, msg));
                }
                _ => return Err(fail(offset, field, "needs a non-empty list of values".into())),
            };
            if path == "sweep" || path.starts_with("sweep.") {
                return Err(fail(offset, field, "a sweep cannot sweep itself".into()));
            }
            keys.push(SweepKey { path, values, offset });
        }
        if keys.is_empty() {
            return Err(fail(table_offset, "sweep".into(), "the table has no keys".into()));
        }
        keys.sort_by_key(|k| k.offset); // file order
        let count = keys.iter().try_fold(1usize, |n, k| n.checked_mul(k.values.len()));
        if count.is_none_or(|n| n > MAX_CASES) {
            return Err(fail(table_offset, "sweep".into(), format!("the grid has more than {MAX_CASES} cases")));
        }
        let mut base: toml::Table = toml::from_str(src).map_err(|e| fail(0, "(document)".into(), e.to_string()))?;
        base.remove("sweep");
        // A table created by a sweep key would replace an included one
        // wholesale, dropping its other keys: ask for the table here instead.
        for k in &keys {
            let top = k.path.split(['.', '[']).next().unwrap_or_default();
            if !base.contains_key(top) {
                let msg = format!("this file has no `{top}`; write the [{top}] table here to sweep its keys");
                return Err(fail(k.offset, format!("sweep.\"{}\"", k.path), msg));
            }
        }
        let sweep = Sweep { path: path.to_path_buf(), src: src.to_string(), base, keys, limits: *limits };
        for index in 0..sweep.len() {
            sweep.problem(&sweep.case(index))?;
        }
        Ok(Some(sweep))
    }

    /// The number of cases.
    pub fn len(&self) -> usize {
        self.keys.iter().map(|k| k.values.len()).product()
    }

    /// Whether the grid has no case; never, as a sweep needs a key and every
    /// key a value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Case `index` (< `len()`), the last key varying fastest.
    pub fn case(&self, index: usize) -> Case {
        let mut rest = index;
        let mut params: Vec<(String, Value)> = self
            .keys
            .iter()
            .rev()
            .map(|k| {
                let v = k.values[rest % k.values.len()].clone();
                rest /= k.values.len();
                (k.path.clone(), v)
            })
            .collect();
        params.reverse();
        Case { index, params }
    }

    /// The problem of one case. An error points at the sweep key that made
    /// the case invalid.
    pub fn problem(&self, case: &Case) -> Result<Problem, ProblemError> {
        let mut root = Value::Table(self.base.clone());
        for (k, (path, value)) in self.keys.iter().zip(&case.params) {
            set(&mut root, path, value.clone()).map_err(|m| self.blame(k, value, m))?;
        }
        let text = toml::to_string(&root).expect("a TOML table serialises");
        parse_problem_with(&text, &self.path, &self.limits).map_err(|e| match e {
            ProblemError::Invalid { field, message, .. } => {
                // Blame the key that sets the field, else the first key.
                let key = self.keys.iter().zip(&case.params).find(|(k, _)| field.starts_with(k.path.as_str()));
                let (k, value) = key.unwrap_or((&self.keys[0], &case.params[0]));
                self.blame(k, &value.1, format!("{field}: {message}"))
            }
            io => io,
        })
    }

    fn blame(&self, key: &SweepKey, value: &Value, message: String) -> ProblemError {
        let field = format!("sweep.\"{}\" = {}", key.path, to_json(value));
        error_at(&self.path, &self.src, key.offset, field, message)
    }

    /// The folder of case `index` under `out`.
    pub fn case_dir(&self, out: &Path, index: usize) -> PathBuf {
        let width = (self.len().max(2) - 1).to_string().len().max(3);
        out.join(format!("case-{index:0width$}"))
    }
}

/// Sets the key at a dotted `path` (`a.b[2].c`) in `root`.
fn set(root: &mut Value, path: &str, value: Value) -> Result<(), String> {
    let mut here = root;
    let mut walked = String::new();
    for part in path.split('.') {
        let (name, indices) = split_indices(part).ok_or_else(|| format!("`{part}` is not `name` or `name[k]`"))?;
        let table = here.as_table_mut().ok_or_else(|| format!("`{walked}` is not a table"))?;
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(name);
        here = table.entry(name.to_string()).or_insert_with(|| Value::Table(toml::Table::new()));
        for k in indices {
            let list = here.as_array_mut().ok_or_else(|| format!("`{walked}` is not a list"))?;
            let len = list.len();
            here = list.get_mut(k).ok_or_else(|| format!("`{walked}` has {len} entries, so no [{k}]"))?;
            walked.push_str(&format!("[{k}]"));
        }
    }
    *here = value;
    Ok(())
}

/// `name[1][2]` → ("name", [1, 2]).
fn split_indices(part: &str) -> Option<(&str, Vec<usize>)> {
    let (name, mut rest) = part.find('[').map_or((part, ""), |i| (&part[..i], &part[i..]));
    if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '-') {
        return None;
    }
    let mut indices = Vec::new();
    while let Some(inner) = rest.strip_prefix('[') {
        let close = inner.find(']')?;
        indices.push(inner[..close].parse().ok()?);
        rest = &inner[close + 1..];
    }
    rest.is_empty().then_some((name, indices))
}

fn to_json(v: &Value) -> Json {
    serde_json::to_value(v).unwrap_or(Json::Null)
}

/// How to run a sweep.
#[derive(Clone, Copy, Debug, Default)]
pub struct SweepOptions {
    /// Run only the cases `index % n == k - 1` of shard `(k, n)`, 1 ≤ k ≤ n.
    pub shard: Option<(usize, usize)>,
    /// Worker threads; all cores when `None`.
    pub jobs: Option<usize>,
}

/// What a sweep did.
#[derive(Debug, Default)]
pub struct SweepOutcome {
    /// Cases of this shard.
    pub cases: usize,
    /// Cases run and written by this call (their folders now complete).
    pub ran: usize,
    /// Complete from an earlier run.
    pub skipped: usize,
    /// Cases that ran but could not be written, with why.
    pub failed: Vec<(usize, String)>,
    /// Complete cases now in `sweep.csv`, from every shard.
    pub indexed: usize,
    /// Case folders the index left out, with why (see [`Index::left_out`]).
    pub left_out: Vec<(PathBuf, String)>,
}

/// Runs the cases of `sweep` (of one shard) not yet complete in `out`, in
/// parallel, then rebuilds `out/sweep.csv`. Every case is checked before any
/// runs, so a sweep that cannot start writes nothing.
pub fn run_sweep(sweep: &Sweep, out: &Path, options: SweepOptions) -> Result<SweepOutcome, SweepError> {
    let (k, n) = options.shard.unwrap_or((1, 1));
    if !(1..=n).contains(&k) {
        return Err(SweepError::Shard { k, n });
    }
    let cases: Vec<Case> = (0..sweep.len()).filter(|i| i % n == k - 1).map(|i| sweep.case(i)).collect();
    let mut problems = Vec::new();
    for case in &cases {
        let problem = sweep.problem(case)?;
        prepare(&problem, None).map_err(|source| SweepError::Case {
            index: case.index,
            params: case.params_json(),
            source: Box::new(source),
        })?;
        problems.push(problem);
    }
    writable(out)?;
    let mut todo = Vec::new();
    for (case, problem) in cases.iter().zip(problems) {
        let dir = sweep.case_dir(out, case.index);
        inside(&dir)?;
        match recorded_params(&dir) {
            Some(p) if p == case.params_json() => continue, // complete
            Some(params) => return Err(SweepError::AnotherSweep { path: dir, params }),
            None => todo.push((case, problem)),
        }
    }
    for (case, _) in &todo {
        remove_temporaries(&sweep.case_dir(out, case.index));
    }
    let mut outcome = SweepOutcome { cases: cases.len(), skipped: cases.len() - todo.len(), ..Default::default() };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(options.jobs.unwrap_or(0)).build()?;
    let bar = ProgressBar::new(todo.len() as u64).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} cases, {elapsed} elapsed, about {eta} to go")
            .expect("the template is valid"),
    );
    let results: Vec<(usize, io::Result<()>)> = pool.install(|| {
        todo.par_iter()
            .map(|(case, problem)| {
                let result = run_case(sweep, out, case, problem);
                bar.inc(1);
                (case.index, result)
            })
            .collect()
    });
    bar.finish_and_clear();
    for (index, result) in results {
        match result {
            Ok(()) => outcome.ran += 1,
            Err(e) => outcome.failed.push((index, e.to_string())),
        }
    }
    let indexed = write_index(out).map_err(SweepError::Index)?;
    (outcome.indexed, outcome.left_out) = (indexed.rows, indexed.left_out);
    Ok(outcome)
}

/// Refuses a case folder that would lead a sweep outside its folder: one
/// that is a symbolic link or holds one, or that is not a folder.
fn inside(dir: &Path) -> Result<(), SweepError> {
    let read = |source: io::Error| SweepError::Read { path: dir.to_path_buf(), source };
    let meta = match std::fs::symlink_metadata(dir) {
        Ok(meta) => meta,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(read(e)),
    };
    if meta.file_type().is_symlink() {
        return Err(SweepError::Link { path: dir.to_path_buf() });
    }
    if !meta.is_dir() {
        let kind = crate::problem::input::file_kind(&meta);
        return Err(SweepError::NotAFolder { path: dir.to_path_buf(), kind });
    }
    for entry in std::fs::read_dir(dir).map_err(read)? {
        let entry = entry.map_err(read)?;
        if entry.file_type().is_ok_and(|t| t.is_symlink()) {
            return Err(SweepError::Link { path: entry.path() });
        }
    }
    Ok(())
}

/// Creates `out` and checks that files can be made in it, so a read-only or
/// missing folder is reported, with its cause, before any case runs.
fn writable(out: &Path) -> Result<(), SweepError> {
    let path = || out.to_path_buf();
    std::fs::create_dir_all(out).map_err(|source| SweepError::CreateFolder { path: path(), source })?;
    // Unique to this process and moment, as shards on several machines share the folder.
    let probe = temporary_beside(&out.join("trident-probe"));
    OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
        .map_err(|source| SweepError::NotWritable { path: path(), source })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Removes the temporary files an interrupted attempt at a case left in its
/// folder (a killed process cannot remove its own). A case folder is written
/// only by the shard that owns the case, which is about to redo it.
fn remove_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with('.') && name.ends_with(".tmp") && entry.file_type().is_ok_and(|t| t.is_file()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

fn run_case(sweep: &Sweep, out: &Path, case: &Case, problem: &Problem) -> io::Result<()> {
    let mut prepared = prepare(problem, None).map_err(io::Error::other)?;
    let log = prepared.play(problem, &mut |_, _| {});
    let mut settings = prepared.settings(problem);
    settings["sweep"] = json!({"case": case.index, "params": case.params_json()});
    write_run(&sweep.case_dir(out, case.index), &problem.model, &log, &problem.world, settings)?;
    Ok(())
}

/// The parameters a complete case folder records, or `None` if it is not
/// complete.
fn recorded_params(dir: &Path) -> Option<Json> {
    Some(summary(dir)?["settings"]["sweep"]["params"].clone())
}

/// The `summary.json` of a case folder, when it is a regular file (not a
/// link) that reads.
fn summary(dir: &Path) -> Option<Json> {
    let path = dir.join("summary.json");
    if !std::fs::symlink_metadata(&path).ok()?.is_file() {
        return None;
    }
    serde_json::from_str(&std::fs::read_to_string(path).ok()?).ok()
}

/// What [`index`] found.
#[derive(Debug, Default)]
pub struct Index {
    /// Cases in `sweep.csv`.
    pub rows: usize,
    /// Folders not indexed, with why: a copy of a case already indexed (the
    /// same key values; the folder named for the case wins), or a symbolic
    /// link, which the index does not follow.
    pub left_out: Vec<(PathBuf, String)>,
}

/// Rebuilds `dir/sweep.csv` from the complete case folders in `dir`: a row
/// per case (by number) with its parameters and every metric. A case is
/// known by its key values, so a copied case folder is left out, and two
/// folders that give one case number different values (folders of two
/// sweeps) are an error. A folder that is not a sweep's (no `sweep.csv`, no
/// case folder) is refused, with nothing written.
pub fn index(dir: &Path) -> io::Result<Index> {
    if let Some(why) = not_a_sweep(dir)? {
        return Err(io::Error::new(io::ErrorKind::InvalidInput, why));
    }
    write_index(dir)
}

/// Why `dir` is not a sweep's folder, if it is not: it holds neither a
/// `sweep.csv` nor a case folder (named `case-N`, or whose `summary.json`
/// records its case), as an ordinary run's folder does not.
fn not_a_sweep(dir: &Path) -> io::Result<Option<String>> {
    if std::fs::symlink_metadata(dir.join("sweep.csv")).is_ok() {
        return Ok(None);
    }
    let named = naming(dir);
    for entry in std::fs::read_dir(dir).map_err(named)? {
        let entry = entry.map_err(named)?;
        if !entry.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let name = entry.file_name();
        let numbered = name.to_string_lossy().strip_prefix("case-").is_some_and(|n| n.parse::<u64>().is_ok());
        if numbered || summary(&entry.path()).is_some_and(|s| s["settings"]["sweep"]["case"].is_u64()) {
            return Ok(None);
        }
    }
    let what = if dir.join("summary.json").is_file() {
        "a run's folder (its summary.json is of one run), not a sweep's"
    } else {
        "not a sweep's folder"
    };
    Ok(Some(format!("{} is {what}: it holds no sweep.csv and no case-NNN folder; nothing written", dir.display())))
}

/// [`index`] without the check that `dir` is a sweep's, for a sweep that has
/// just run in it (whose cases may all have failed).
fn write_index(dir: &Path) -> io::Result<Index> {
    let named = naming(dir);
    // Every complete case folder: its path, summary and case number.
    let mut folders: Vec<(PathBuf, Json, u64)> = Vec::new();
    let mut left_out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(named)? {
        let entry = entry.map_err(named)?;
        let path = entry.path();
        if entry.file_type().is_ok_and(|t| t.is_symlink()) {
            if path.join("summary.json").exists() {
                left_out.push((path, "a symbolic link, not followed".to_string()));
            }
            continue;
        }
        let Some(summary) = entry.file_type().is_ok_and(|t| t.is_dir()).then(|| summary(&path)).flatten() else {
            continue;
        };
        if let Some(case) = summary["settings"]["sweep"]["case"].as_u64() {
            folders.push((path, summary, case));
        }
    }
    // Folders named for their case first, then by name, so a copy never wins.
    let own_name = |path: &Path, case: u64| {
        let name = path.file_name().map(|f| f.to_string_lossy().to_string()).unwrap_or_default();
        name.strip_prefix("case-").and_then(|n| n.parse::<u64>().ok()) == Some(case)
    };
    folders.sort_by_cached_key(|(path, _, case)| (!own_name(path, *case), path.clone()));
    let mut rows: Vec<(u64, Map<String, Json>)> = Vec::new();
    let mut by_values: HashMap<String, PathBuf> = HashMap::new();
    let mut by_case: HashMap<u64, (PathBuf, String)> = HashMap::new();
    for (path, summary, case) in folders {
        let params = &summary["settings"]["sweep"]["params"];
        let values = params.to_string();
        if let Some(first) = by_values.get(&values) {
            let why = format!("a copy of case {case} in {} (the same key values)", first.display());
            left_out.push((path, why));
            continue;
        }
        if let Some((other, theirs)) = by_case.get(&case) {
            let message = format!(
                "{} and {} are both case {case}, with other values ({values} and {theirs}): folders of two sweeps",
                other.display(),
                path.display()
            );
            return Err(io::Error::new(io::ErrorKind::InvalidData, message));
        }
        by_values.insert(values.clone(), path.clone());
        by_case.insert(case, (path.clone(), values));
        let mut row = Map::new();
        row.insert("case".into(), json!(case));
        row.insert("folder".into(), json!(path.file_name().map(|f| f.to_string_lossy()).unwrap_or_default()));
        if let Some(params) = params.as_object() {
            row.extend(params.clone());
        }
        table::flatten("", &summary["metrics"], &mut row);
        rows.push((case, row));
    }
    rows.sort_by_key(|(case, _)| *case);
    let rows: Vec<Map<String, Json>> = rows.into_iter().map(|(_, row)| row).collect();
    write_atomically(&dir.join("sweep.csv"), &table::csv(&rows))?;
    left_out.sort();
    Ok(Index { rows: rows.len(), left_out })
}
