//! `formation-cli sweep`: the Cartesian product of `--set KEY=V1,V2,...` values, each point
//! replicated over `--seeds K` seeds, one run a core, one CSV (or JSON lines) row a run
//! (docs/ARCHITECTURE.md).
//!
//! Everything the user typed is checked before the first run: the `--set` syntax (lists and
//! `start:stop:step` ranges), that every key names a scenario key, that every value loads
//! when set alone, and that the scenario (and its world, when it is shared) loads. A point
//! that fails only in combination (d0 of one axis beyond d1 of another), or whose world does
//! not load, is an error row: the other runs go on, every row is written, and the exit code
//! is 1. With `--seeds K > 1` over a scenario that draws nothing at random a warning says
//! that the seeds' rows will be identical. Rows come out in a
//! stable order, whatever the thread count: parameter points in `--set` order (the first key
//! varies slowest), and within a point the seeds `base, base + 1, …, base + K − 1`, `base`
//! being the point's `sim.seed`.

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::Args;
use formation_core::error::number;
use formation_core::world::World;
use formation_core::{MetricValue, Metrics, Scenario, Simulation};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::output::{check_extension, check_writable, print, write_atomic};
use crate::{Failure, interrupted, pool};

/// Arguments of `sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The scenario file (TOML).
    scenario: PathBuf,
    /// A swept key and its values, e.g. `links.vehicle.xi=0.05,0.2,0.4` or a range
    /// `sim.kappa=1:3:0.5` (start:stop:step, stop included; ranges and values mix, `0,1:3:1`)
    /// (repeatable; the runs are the Cartesian product). Commas inside `[...]`, `{...}` or
    /// quotes do not split.
    #[arg(long = "set", value_name = "KEY=V1,V2,...")]
    set: Vec<String>,
    /// Replicates of every parameter point; replicate k uses seed `sim.seed + k`.
    #[arg(long, value_name = "K", default_value_t = 1)]
    seeds: u64,
    /// Steps of every run (overrides `sim.steps`).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
    steps: Option<u64>,
    /// Worker threads: simulations run side by side, one a thread (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// The output file, written when the sweep ends (also after Ctrl-C).
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
    /// Write JSON lines (one object a run, same fields) instead of CSV.
    #[arg(long)]
    jsonl: bool,
}

/// One swept value: the text given (what the scenario override reads) and its TOML reading
/// (what the output cell shows: ints as ints, floats in shortest round-trip form).
#[derive(Debug)]
struct Value {
    text: String,
    toml: toml::Value,
}

/// One swept key and its values, in the order given.
#[derive(Debug)]
struct Axis {
    key: String,
    values: Vec<Value>,
}

/// Everything a run needs, checked before the first one.
#[derive(Debug)]
struct Plan {
    scenario: PathBuf,
    axes: Vec<Axis>,
    /// Overrides every run shares (`--steps`), applied after the swept ones.
    fixed: Vec<(String, String)>,
    seeds: u64,
    /// The unswept scenario's `sim.seed`: the seed column of a point that does not load.
    base_seed: u64,
    /// The world every run shares, unless a swept key changes the world.
    world: Option<Arc<World>>,
}

/// One run's place in the sweep.
#[derive(Debug, Clone, Copy)]
struct Job {
    point: usize,
    replicate: u64,
}

/// One finished run.
#[derive(Debug)]
struct Row {
    job: Job,
    seed: u64,
    outcome: Result<Metrics, String>,
}

pub fn sweep(args: &SweepArgs) -> Result<(), Failure> {
    let plan = plan(args)?;
    check_writable(&args.out)?;
    let jobs: Vec<Job> =
        (0..plan.points()).flat_map(|point| (0..plan.seeds).map(move |replicate| Job { point, replicate })).collect();
    let total = jobs.len();
    let pool = pool(args.threads)?;
    let bar = progress_bar(total as u64);
    let start = Instant::now();
    let results: Vec<Option<Row>> = pool.install(|| {
        jobs.par_iter()
            // One run a task, so that idle workers steal runs, not halves of the list.
            .with_max_len(1)
            .map(|&job| {
                // After Ctrl-C no new run starts; the ones under way stop at their next step.
                let row = if interrupted() { None } else { plan.run(job) };
                if row.is_some() {
                    bar.inc(1);
                }
                row
            })
            .collect()
    });
    bar.finish_and_clear();
    let rows: Vec<Row> = results.into_iter().flatten().collect();
    let text = if args.jsonl { plan.jsonl(&rows) } else { plan.csv(&rows) };
    write_atomic(&args.out, |w| w.write_all(text.as_bytes()))?;
    let out = args.out.display();
    if interrupted() {
        eprintln!("interrupted: {} of {total} runs written to {out}, {} left", rows.len(), total - rows.len());
        return Err(Failure::Interrupted);
    }
    let failed: Vec<&Row> = rows.iter().filter(|r| r.outcome.is_err()).collect();
    print(&format!(
        "{out}: {total} runs ({} points x {} seeds), {} failed, {:.1} s\n",
        plan.points(),
        plan.seeds,
        failed.len(),
        start.elapsed().as_secs_f64()
    ));
    match failed.first() {
        None => Ok(()),
        Some(first) => {
            let why = first.outcome.as_ref().err().map_or("", String::as_str);
            Err(Failure::Other(anyhow::anyhow!(
                "{} of {total} runs failed (the error column of {out} says why); first, {} seed {}: {why}",
                failed.len(),
                plan.describe(first.job.point),
                first.seed
            )))
        }
    }
}

/// Turns the arguments into a [`Plan`], or says what is wrong with them (exit 2).
fn plan(args: &SweepArgs) -> Result<Plan, Failure> {
    if args.seeds == 0 {
        return Err(Failure::Input("--seeds must be at least 1".into()));
    }
    check_extension("--out", &args.out, if args.jsonl { "jsonl" } else { "csv" })?;
    let mut axes: Vec<Axis> = Vec::with_capacity(args.set.len());
    for kv in &args.set {
        let axis = parse_axis(kv)?;
        if axes.iter().any(|a| a.key == axis.key) {
            return Err(Failure::Input(format!("--set {}: the key is swept twice", axis.key)));
        }
        axes.push(axis);
    }
    let runs = axes.iter().try_fold(args.seeds, |n, a| n.checked_mul(a.values.len() as u64));
    if runs.is_none_or(|n| n > RUNS_MAX) {
        let points = axes.iter().map(|a| a.values.len().to_string()).collect::<Vec<_>>().join(" x ");
        let points = if points.is_empty() { "1".to_string() } else { points };
        return Err(Failure::Input(format!(
            "--set and --seeds: {points} points x {} seeds is more than {RUNS_MAX} runs in one sweep",
            args.seeds
        )));
    }
    let mut fixed = Vec::new();
    if let Some(steps) = args.steps {
        if let Some(a) = axes.iter().find(|a| a.key == "sim.steps" || a.key == "sim") {
            return Err(Failure::Input(format!("--steps and --set {}: give one of them", a.key)));
        }
        fixed.push(("sim.steps".to_string(), steps.to_string()));
    }
    let base = Scenario::from_file(&args.scenario, &fixed).map_err(formation_core::Error::from)?;
    // Every dotted key must name a scenario key. Most are in the effective scenario (every
    // default filled in); optional tables (`[goal]`, a bump) are not, so those are checked
    // by loading the scenario with the key set.
    for axis in &axes {
        if !base.has_key(&axis.key) {
            check_key(&args.scenario, axis)?;
        }
        check_values(&args.scenario, &fixed, axis)?;
    }
    if args.seeds > 1 && !base.uses_seed() && !axes.iter().any(|a| Scenario::key_feeds_seed(&a.key)) {
        eprintln!(
            "warning: --seeds {}: the scenario draws nothing at random (no random forces, sonar noise or \
             random layout), so every seed of a point gives the same row",
            args.seeds
        );
    }
    // Load the world once and share it, unless a run's world depends on a swept key.
    let world = if axes.iter().any(|a| Scenario::key_changes_world(&a.key)) {
        None
    } else {
        let sim = Simulation::new(&base)?;
        for w in sim.warnings() {
            eprintln!("warning: {w}");
        }
        Some(Arc::new(sim.world().clone()))
    };
    Ok(Plan { scenario: args.scenario.clone(), axes, fixed, seeds: args.seeds, base_seed: base.sim.seed, world })
}

/// Splits `KEY=V1,V2,...` into the key and its values.
fn parse_axis(kv: &str) -> Result<Axis, Failure> {
    let Some((key, list)) = kv.split_once('=') else {
        return Err(Failure::Input(format!("--set {kv}: expected KEY=V1,V2,...")));
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(Failure::Input(format!("--set {kv}: expected a dotted scenario key before `=`")));
    }
    let mut values = Vec::new();
    for text in split_values(list) {
        let text = text.trim();
        if text.is_empty() {
            return Err(Failure::Input(format!("--set {kv}: empty value in the list")));
        }
        match range(text) {
            Some(Ok(points)) => values.extend(points.into_iter().map(|t| Value { toml: toml_value(&t), text: t })),
            Some(Err(why)) => return Err(Failure::Input(format!("--set {kv}: {text}: {why}"))),
            None => values.push(Value { text: text.to_string(), toml: toml_value(text) }),
        }
    }
    Ok(Axis { key: key.to_string(), values })
}

/// Most points a range may expand to.
const RANGE_MAX: usize = 100_000;

/// Most runs (points × seeds) one sweep holds: every row is kept until the file is written.
const RUNS_MAX: u64 = 1_000_000;

/// `start:stop:step`, inclusive of `stop` (within a millionth of a step), as the values
/// `start + k·step` (no accumulated rounding), integers when all three are; `None` when
/// `text` is not three numbers joined by colons.
fn range(text: &str) -> Option<Result<Vec<String>, String>> {
    let parts: Vec<&str> = text.split(':').map(str::trim).collect();
    let [a, b, c] = parts.as_slice() else { return None };
    if let (Ok(start), Ok(stop), Ok(step)) = (a.parse::<i64>(), b.parse::<i64>(), c.parse::<i64>()) {
        // In i128: the span of two i64 does not fit one.
        let span = i128::from(stop) - i128::from(start);
        if step == 0 || span.signum() * i128::from(step.signum()) < 0 {
            return Some(Err("the step must be non-zero and go from start toward stop".into()));
        }
        let n = span / i128::from(step) + 1;
        if n > RANGE_MAX as i128 {
            return Some(Err(format!("{n} values, more than {RANGE_MAX}")));
        }
        let n = n as i64;
        return Some(Ok((0..n).map(|k| (start + k * step).to_string()).collect()));
    }
    let (Ok(start), Ok(stop), Ok(step)) = (a.parse::<f64>(), b.parse::<f64>(), c.parse::<f64>()) else { return None };
    if ![start, stop, step].iter().all(|v| v.is_finite()) {
        return Some(Err("start, stop and step must be finite".into()));
    }
    let span = (stop - start) / step;
    if step == 0.0 || span < -1e-6 {
        return Some(Err("the step must be non-zero and go from start toward stop".into()));
    }
    let n = (span + 1e-6).floor() + 1.0;
    if n > RANGE_MAX as f64 {
        return Some(Err(format!("{} values, more than {RANGE_MAX}", number(n))));
    }
    // As many decimals as the inputs have (0.1 · 3 prints 0.3), at least one so that the
    // value stays a float; shortest round-trip text where an input has an exponent.
    let decimals = parts.iter().map(|p| p.split_once('.').map_or(0, |(_, f)| f.len())).max().unwrap_or(0).max(1);
    let exponent = parts.iter().any(|p| p.contains(['e', 'E']));
    let float = |v: f64| if exponent { format!("{v:?}") } else { format!("{v:.decimals$}") };
    Some(Ok((0..n as u64).map(|k| float(start + k as f64 * step)).collect()))
}

/// Splits at the commas that are not inside brackets, braces or quotes.
fn split_values(list: &str) -> Vec<&str> {
    let (mut parts, mut depth, mut quote, mut start) = (Vec::new(), 0_i32, None, 0);
    for (i, c) in list.char_indices() {
        match (quote, c) {
            (Some(q), _) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                parts.push(&list[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&list[start..]);
    parts
}

/// A value as the scenario override reads it: TOML, or else a bare string (as
/// `formation_core::scenario::apply_override` does).
fn toml_value(text: &str) -> toml::Value {
    toml::from_str::<toml::Table>(&format!("v = {text}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

/// Checks a key the effective scenario does not show by loading the scenario with the key
/// set to its first value: unknown when the error is about one of the key's own segments.
fn check_key(scenario: &Path, axis: &Axis) -> Result<(), Failure> {
    let unknown = |message: &str| Failure::Input(format!("--set {}: not a scenario key ({message})", axis.key));
    let Some(value) = axis.values.first() else { return Ok(()) };
    match Scenario::from_file(scenario, &[(axis.key.clone(), value.text.clone())]) {
        Err(e @ formation_core::ScenarioError::Override(_)) => Err(unknown(&e.to_string())),
        Err(e) if is_unknown(&e, &axis.key) => Err(unknown(&e.to_string())),
        // Loads, or a known key with a value the scenario refuses: an error row later.
        _ => Ok(()),
    }
}

/// Whether `e` says that `key` itself, or a table on its path, is not in the format.
fn is_unknown(e: &formation_core::ScenarioError, key: &str) -> bool {
    matches!(e, formation_core::ScenarioError::UnknownKey { key: unknown, .. }
        if key == unknown || key.starts_with(&format!("{unknown}.")))
}

/// Every value of `axis`, set alone over the unswept scenario, must load: a value the
/// scenario refuses is bad input of the sweep (exit 2) before any run. Values that fail only
/// in combination with another axis's are error rows.
fn check_values(scenario: &Path, fixed: &[(String, String)], axis: &Axis) -> Result<(), Failure> {
    for v in &axis.values {
        let mut o = fixed.to_vec();
        o.push((axis.key.clone(), v.text.clone()));
        if let Err(e) = Scenario::from_file(scenario, &o) {
            return Err(Failure::Input(format!("--set {}={}: {e}", axis.key, v.text)));
        }
    }
    Ok(())
}

impl Plan {
    /// Parameter points: the product of the value counts (1 without `--set`).
    fn points(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// The value of every axis at `point`, the first axis varying slowest.
    fn values(&self, point: usize) -> Vec<&Value> {
        let mut rest = point;
        let mut out: Vec<&Value> = self
            .axes
            .iter()
            .rev()
            .map(|a| {
                let v = &a.values[rest % a.values.len()];
                rest /= a.values.len();
                v
            })
            .collect();
        out.reverse();
        out
    }

    /// `key=value ...` of a point, for messages.
    fn describe(&self, point: usize) -> String {
        let pairs: Vec<String> =
            self.axes.iter().zip(self.values(point)).map(|(a, v)| format!("{}={}", a.key, v.text)).collect();
        if pairs.is_empty() { "the scenario".into() } else { pairs.join(" ") }
    }

    /// Runs one job on the calling thread; `None` when Ctrl-C stopped it.
    fn run(&self, job: Job) -> Option<Row> {
        let fallback_seed = self.base_seed.saturating_add(job.replicate);
        let fail = |seed: u64, message: String| Some(Row { job, seed, outcome: Err(message) });
        let mut overrides: Vec<(String, String)> =
            self.axes.iter().zip(self.values(job.point)).map(|(a, v)| (a.key.clone(), v.text.clone())).collect();
        overrides.extend(self.fixed.iter().cloned());
        let mut scenario = match Scenario::from_file(&self.scenario, &overrides) {
            Ok(s) => s,
            Err(e) => return fail(fallback_seed, e.to_string()),
        };
        let Some(seed) = scenario.sim.seed.checked_add(job.replicate) else {
            return fail(
                fallback_seed,
                format!("sim.seed {} + replicate {} overflows", scenario.sim.seed, job.replicate),
            );
        };
        scenario.sim.seed = seed;
        let built = match &self.world {
            Some(world) => Simulation::with_world(&scenario, Arc::clone(world)),
            None => Simulation::new(&scenario),
        };
        let mut sim = match built {
            Ok(sim) => sim,
            Err(e) => return fail(seed, e.to_string()),
        };
        // As `run` does: `sim.steps` steps, or fewer once every follower has arrived when the
        // scenario asks for it. Stepping inside this worker; the pool is the sweep's.
        let stopped = sim.run_observed(scenario.sim.steps, |_, _| {
            if interrupted() { std::ops::ControlFlow::Break(()) } else { std::ops::ControlFlow::Continue(()) }
        });
        stopped.ok()?;
        Some(Row { job, seed, outcome: Ok(sim.metrics()) })
    }

    /// The column names: swept keys, `seed`, every metric, `error`.
    fn columns(&self) -> Vec<&str> {
        let mut cols: Vec<&str> = self.axes.iter().map(|a| a.key.as_str()).collect();
        cols.push("seed");
        cols.extend(Metrics::NAMES);
        cols.push("error");
        cols
    }

    /// The cells of a row, in [`Self::columns`] order (`None` = empty / null).
    fn cells<'a>(&'a self, row: &'a Row) -> Vec<Cell<'a>> {
        let mut cells: Vec<Cell<'a>> = self.values(row.job.point).into_iter().map(Cell::Value).collect();
        cells.push(Cell::Int(row.seed));
        match &row.outcome {
            Ok(m) => {
                let entries = m.entries();
                cells.extend(Metrics::NAMES.iter().map(|name| {
                    entries.iter().find(|(n, _)| n == name).map_or(Cell::Empty, |(_, v)| Cell::Metric(*v))
                }));
                cells.push(Cell::Text(""));
            }
            Err(message) => {
                cells.extend(Metrics::NAMES.iter().map(|_| Cell::Empty));
                cells.push(Cell::Text(message));
            }
        }
        cells
    }

    /// The rows as CSV (RFC 4180 quoting), with a header.
    fn csv(&self, rows: &[Row]) -> String {
        let mut s = self.columns().iter().map(|c| csv_field(c)).collect::<Vec<_>>().join(",");
        s.push('\n');
        for row in rows {
            let line: Vec<String> = self.cells(row).iter().map(|c| csv_field(&c.text())).collect();
            s += &line.join(",");
            s.push('\n');
        }
        s
    }

    /// The rows as JSON lines, one object a run, fields in column order.
    fn jsonl(&self, rows: &[Row]) -> String {
        let cols = self.columns();
        let mut s = String::new();
        for row in rows {
            s.push('{');
            for (i, (col, cell)) in cols.iter().zip(self.cells(row)).enumerate() {
                if i > 0 {
                    s.push(',');
                }
                let _ = write!(s, "{}:{}", serde_json::Value::from(*col), cell.json());
            }
            s.push_str("}\n");
        }
        s
    }
}

/// One output cell.
#[derive(Debug)]
enum Cell<'a> {
    Empty,
    Int(u64),
    Metric(MetricValue),
    Value(&'a Value),
    Text(&'a str),
}

impl Cell<'_> {
    /// The CSV text: ints as ints, floats in Rust's shortest round-trip form.
    fn text(&self) -> String {
        match self {
            Cell::Empty => String::new(),
            Cell::Int(i) | Cell::Metric(MetricValue::Int(i)) => i.to_string(),
            Cell::Metric(MetricValue::Float(f)) => f.to_string(),
            Cell::Value(v) => match &v.toml {
                toml::Value::Integer(i) => i.to_string(),
                toml::Value::Float(f) => f.to_string(),
                toml::Value::Boolean(b) => b.to_string(),
                toml::Value::String(s) => s.clone(),
                _ => v.text.clone(),
            },
            Cell::Text(s) => (*s).to_string(),
        }
    }

    /// The JSON value (non-finite floats, which JSON lacks, become null).
    fn json(&self) -> serde_json::Value {
        match self {
            Cell::Empty => serde_json::Value::Null,
            Cell::Int(i) | Cell::Metric(MetricValue::Int(i)) => (*i).into(),
            Cell::Metric(MetricValue::Float(f)) => (*f).into(),
            Cell::Value(v) => serde_json::to_value(&v.toml).unwrap_or_else(|_| v.text.clone().into()),
            Cell::Text(s) => (*s).into(),
        }
    }
}

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180). By hand:
/// the rows are written whole from known cells, and this one rule is all a CSV crate would do.
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_string() }
}

/// A progress bar with ETA on stderr; hidden when stderr is not a terminal.
fn progress_bar(len: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    if let Ok(style) =
        ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {pos}/{len} runs, {per_sec}, ETA {eta}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.enable_steady_tick(Duration::from_millis(250));
    bar
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_include_stop_without_drift() {
        let r = |t: &str| range(t).unwrap().unwrap();
        assert_eq!(r("1:3:0.5"), ["1.0", "1.5", "2.0", "2.5", "3.0"]);
        // 0.1 steps: 0.1 · k, not a running sum, printed to the inputs' decimals; 0.3 is kept.
        assert_eq!(r("0:0.3:0.1"), ["0.0", "0.1", "0.2", "0.3"]);
        assert_eq!(r("0:0.25:0.125"), ["0.000", "0.125", "0.250"]);
        assert_eq!(r("0:2e-1:1e-1"), ["0.0", "0.1", "0.2"]);
        assert_eq!(r("10:0:-5"), ["10", "5", "0"]);
        assert_eq!(r("1:4:2"), ["1", "3"]);
        assert!(range("1:3:0").unwrap().is_err() && range("3:1:1").unwrap().is_err());
        assert!(range("0:1e9:1e-3").unwrap().is_err(), "too many values");
        assert!(range("a:b:c").is_none() && range("[1, 2]").is_none() && range("1:2").is_none());
        let axis = parse_axis("sim.kappa=0,1:2:0.5").unwrap();
        let texts: Vec<&str> = axis.values.iter().map(|v| v.text.as_str()).collect();
        assert_eq!(texts, ["0", "1.0", "1.5", "2.0"]);
    }

    #[test]
    fn values_split_at_top_level_commas() {
        assert_eq!(split_values("0.1,0.2, 3"), ["0.1", "0.2", " 3"]);
        assert_eq!(split_values("[[1,2],[3,4]],[]"), ["[[1,2],[3,4]]", "[]"]);
        assert_eq!(split_values("\"a,b\",'c,d',{ a = 1, b = 2 }"), ["\"a,b\"", "'c,d'", "{ a = 1, b = 2 }"]);
        assert_eq!(split_values("x"), ["x"]);
    }

    #[test]
    fn cells_keep_ints_and_print_floats_shortest() {
        let v = |t: &str| Value { text: t.into(), toml: toml_value(t) };
        let (a, b, c, d) = (v("2"), v("0.1"), v("2.0"), v("virtual"));
        assert_eq!(Cell::Value(&a).text(), "2");
        assert_eq!(Cell::Value(&b).text(), "0.1");
        assert_eq!(Cell::Value(&c).text(), "2");
        assert_eq!(Cell::Value(&d).text(), "virtual");
        assert_eq!(Cell::Value(&a).json(), serde_json::json!(2));
        assert_eq!(Cell::Value(&c).json(), serde_json::json!(2.0));
        assert_eq!(Cell::Metric(MetricValue::Float(0.1 + 0.2)).text(), "0.30000000000000004");
        assert_eq!(csv_field("a,\"b\""), "\"a,\"\"b\"\"\"");
    }
}
