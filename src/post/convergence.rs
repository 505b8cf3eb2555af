//! Resolution studies: one case run at several particle spacings l0, a few scalar results
//! compared across them, and the observed order of convergence.
//!
//! [`convergence`] runs the case at each l0 in turn (frames off) into `DIR/l0_<value>/`, with
//! the usual outputs of a run (`case.toml`, `series.csv`, `summary.json` and the time plots),
//! then writes `DIR/convergence.csv` and `DIR/convergence.png`.
//!
//! The quantities: with a body, the peak vertical force (largest `force_y`), each sensor's peak
//! pressure and the body's downward velocity [`VELOCITY_DELAY`] after entry (interpolated in
//! `series.csv`; NaN when the run ended before then or the body never entered); without one,
//! the largest `max_speed` and the final `kinetic_energy`. A body prescribed at a constant
//! velocity V adds its force coefficient F/(ρV³t), t the time after entry, averaged over the
//! steps of [`COEFFICIENT_WINDOW`] after entry: a mean over many steps, it converges where a
//! single step's peak does not, and it is what the theories of `post::theory` predict. Pressure
//! probes add their peaks in both cases. A run that fails gives NaN for every quantity.
//!
//! The observed order comes from the three finest resolutions h1 < h2 < h3 with values f1, f2,
//! f3: p = ln(|f3 − f2| / |f2 − f1|) / ln(r), with the refinement ratio r = h2 / h1 taken as
//! constant.

use crate::io::case::{Case, Overrides};
use crate::io::output::write_atomic;
use crate::post::plot::{self, Chart, Table};
use crate::run::{RunOptions, Simulation};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Time after entry at which the body's downward velocity is taken (s).
pub const VELOCITY_DELAY: f64 = 0.020;

/// The window after entry (s) over which the force coefficient of a body at constant velocity
/// is averaged: from 5 ms, once the flow about the keel is established, to 25 ms, before the
/// spray roots of the presets' 30° wedge reach its chines.
pub const COEFFICIENT_WINDOW: [f64; 2] = [0.005, 0.025];

/// The constant speed of a body prescribed at a constant velocity, if it is one.
fn constant_speed(b: &crate::io::case::BodySpec) -> Option<f64> {
    match (b.motion, b.velocity) {
        (crate::io::case::MotionKind::Prescribed, Some([vx, vy])) if vx.hypot(vy) > 0.0 => {
            Some(vx.hypot(vy))
        }
        _ => None,
    }
}

/// The mean of F/(ρV³t) over the steps whose time after entry lies in [`COEFFICIENT_WINDOW`]
/// (NaN when there is none).
pub fn force_coefficient(t: &[f64], force: &[f64], t_entry: f64, rho: f64, v: f64) -> f64 {
    let [a, b] = COEFFICIENT_WINDOW;
    let c: Vec<f64> = t
        .iter()
        .zip(force)
        .map(|(&t, &f)| (t - t_entry, f))
        .filter(|&(s, _)| s >= a && s <= b)
        .map(|(s, f)| f / (rho * v.powi(3) * s))
        .collect();
    if c.is_empty() {
        f64::NAN
    } else {
        c.iter().sum::<f64>() / c.len() as f64
    }
}

/// Name of the study's table in the output directory.
pub const CSV_NAME: &str = "convergence.csv";
/// Name of the study's chart in the output directory.
pub const PNG_NAME: &str = "convergence.png";

/// Choices of [`convergence`].
#[derive(Clone, Debug, Default)]
pub struct ConvergenceOptions {
    /// Output directory of the study; run k goes into `out/l0_<l0[k]>/`.
    pub out: PathBuf,
    /// Particle spacings (m), run in this order; positive and distinct.
    pub l0: Vec<f64>,
    /// Time step of every run (s), replacing the case's.
    pub dt: Option<f64>,
    /// End time of every run (s), replacing the case's.
    pub end_time: Option<f64>,
    /// Overwrite non-empty run directories.
    pub force: bool,
    /// Show each run's progress line on the terminal.
    pub progress: bool,
    /// Draw each run's time plots into its `plots/`.
    pub plots: bool,
}

/// Why a study could not be carried out.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum StudyError {
    /// Bad input found before any run (exit status 2).
    Input(String),
    /// The study's table or chart could not be written (exit status 3).
    Output(String),
}

impl StudyError {
    /// The process exit status for this error.
    pub fn exit_status(&self) -> u8 {
        match self {
            StudyError::Input(_) => 2,
            StudyError::Output(_) => 3,
        }
    }
}

impl std::fmt::Display for StudyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StudyError::Input(m) | StudyError::Output(m) => f.write_str(m),
        }
    }
}

/// One scalar result compared across resolutions.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    /// Column name in `convergence.csv`, e.g. `force_y_max`.
    pub name: String,
    /// Unit (SI).
    pub unit: &'static str,
}

/// One run of the study.
#[derive(Clone, Debug)]
pub struct Resolution {
    /// Particle spacing (m).
    pub l0: f64,
    /// Output directory of the run.
    pub dir: PathBuf,
    /// Fluid particles at the start.
    pub fluid_particles: usize,
    /// Simulated time reached (s).
    pub t_end: f64,
    /// Why the run failed, if it did.
    pub error: Option<String>,
    /// The value of each quantity of [`Study::quantities`] (NaN when unavailable).
    pub values: Vec<f64>,
}

/// The observed order of convergence of one quantity.
pub type Order = Result<f64, &'static str>;

/// The result of [`convergence`].
#[derive(Clone, Debug)]
pub struct Study {
    /// Case name.
    pub case: String,
    /// The quantities compared.
    pub quantities: Vec<Quantity>,
    /// The runs, in the order they were made.
    pub runs: Vec<Resolution>,
    /// Per quantity, the observed order from the three finest resolutions, or why there is
    /// none.
    pub orders: Vec<Order>,
    /// Refinement ratio h2 / h1 of the two finest resolutions, when there are three or more.
    pub ratio: Option<f64>,
    /// Whether the three finest resolutions have a constant ratio (within 1 %).
    pub constant_ratio: bool,
    /// `convergence.csv`.
    pub csv: PathBuf,
    /// `convergence.png`.
    pub png: PathBuf,
}

impl Study {
    /// Number of runs that failed.
    pub fn failed(&self) -> usize {
        self.runs.iter().filter(|r| r.error.is_some()).count()
    }

    /// The runs sorted from the finest l0 to the coarsest.
    pub fn finest_first(&self) -> Vec<&Resolution> {
        let mut r: Vec<&Resolution> = self.runs.iter().collect();
        r.sort_by(|a, b| a.l0.total_cmp(&b.l0));
        r
    }

    /// A plain-text report: the table, the observed orders and the files written.
    pub fn report(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "convergence of {} over {} resolutions:",
            self.case,
            self.runs.len()
        );
        let mut header = vec![
            "l0 (m)".to_string(),
            "fluid".to_string(),
            "t_end (s)".to_string(),
        ];
        header.extend(
            self.quantities
                .iter()
                .map(|q| format!("{} ({})", q.name, q.unit)),
        );
        let mut rows = vec![header];
        for r in self.finest_first().into_iter().rev() {
            let mut row = vec![
                format!("{}", r.l0),
                r.fluid_particles.to_string(),
                format!("{:.4}", r.t_end),
            ];
            row.extend(r.values.iter().map(|&v| significant(v)));
            if r.error.is_some() {
                row.push("(failed)".into());
            }
            rows.push(row);
        }
        let ncol = rows.iter().map(Vec::len).max().unwrap_or(0);
        let widths: Vec<usize> = (0..ncol)
            .map(|k| {
                rows.iter()
                    .filter_map(|r| r.get(k))
                    .map(String::len)
                    .max()
                    .unwrap_or(0)
            })
            .collect();
        for row in &rows {
            let cells: Vec<String> = row
                .iter()
                .enumerate()
                .map(|(k, c)| format!("{c:<w$}", w = widths[k]))
                .collect();
            let _ = writeln!(s, "  {}", cells.join("  ").trim_end());
        }
        for r in self.finest_first().into_iter().rev() {
            if let Some(e) = &r.error {
                let _ = writeln!(s, "run at l0 = {} failed: {e}", r.l0);
            }
        }
        let _ = writeln!(s, "{}", self.order_heading());
        for (q, o) in self.quantities.iter().zip(&self.orders) {
            let _ = writeln!(s, "  {}: {}", q.name, order_text(o));
        }
        let _ = writeln!(s, "wrote {} and {}", self.csv.display(), self.png.display());
        s
    }

    /// Which resolutions the observed order comes from, and the ratio.
    fn order_source(&self) -> String {
        let fine = self.finest_first();
        match self.ratio {
            Some(r) => {
                let h: Vec<String> = fine.iter().take(3).map(|r| format!("{}", r.l0)).collect();
                let note = if self.constant_ratio {
                    ""
                } else {
                    "; the ratio is not constant, so p is approximate"
                };
                format!(
                    "from the three finest l0 = {} m (f1 at the finest, r = h2/h1 = {r:.4}){note}",
                    h.join(", ")
                )
            }
            None => "n/a with fewer than three resolutions".to_string(),
        }
    }

    /// The line introducing the observed orders.
    fn order_heading(&self) -> String {
        match self.ratio {
            Some(_) => format!("observed order of convergence {}:", self.order_source()),
            None => "observed order of convergence (needs three resolutions):".to_string(),
        }
    }
}

/// `p` with two decimals, or `n/a (reason)`.
fn order_text(o: &Order) -> String {
    match o {
        Ok(p) => format!("{p:.2}"),
        Err(why) => format!("n/a ({why})"),
    }
}

/// Four significant digits, in exponent form when very large or small.
fn significant(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i64).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        format!("{v:.3e}")
    }
}

/// Parses a comma-separated list of particle spacings: every entry a positive number, at
/// least one, none repeated. Errors are one line naming the flag `--l0`.
pub fn parse_l0_list(text: &str) -> Result<Vec<f64>, String> {
    let mut out: Vec<f64> = Vec::new();
    for field in text.split(',').map(str::trim) {
        if field.is_empty() {
            if text.trim().is_empty() {
                return Err("--l0 needs at least one spacing (e.g. --l0 0.02,0.01,0.005)".into());
            }
            return Err(format!("--l0 has an empty entry in '{text}'"));
        }
        let v: f64 = field
            .parse()
            .map_err(|_| format!("--l0: '{field}' is not a number"))?;
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("--l0: spacings must be positive (got {field})"));
        }
        if out.contains(&v) {
            return Err(format!("--l0: {field} is given twice"));
        }
        out.push(v);
    }
    Ok(out)
}

/// The value of the series (`t`, `v`) at time `at`, linear between rows; NaN outside the rows'
/// time span or for an empty series.
pub fn value_at(t: &[f64], v: &[f64], at: f64) -> f64 {
    let n = t.len().min(v.len());
    if n == 0 || !at.is_finite() || at < t[0] || at > t[n - 1] {
        return f64::NAN;
    }
    let k = t[..n].partition_point(|&x| x < at);
    if k == 0 {
        return v[0];
    }
    let (t0, t1) = (t[k - 1], t[k]);
    if t1 <= t0 {
        return v[k];
    }
    v[k - 1] + (v[k] - v[k - 1]) * (at - t0) / (t1 - t0)
}

/// The refinement ratio h2 / h1 of the two finest spacings, and whether h3 / h2 matches it
/// within 1 %; `None` with fewer than three spacings.
pub fn refinement_ratio(l0: &[f64]) -> Option<(f64, bool)> {
    let mut h = l0.to_vec();
    h.sort_by(f64::total_cmp);
    if h.len() < 3 {
        return None;
    }
    let r = h[1] / h[0];
    let r2 = h[2] / h[1];
    Some((r, (r2 / r - 1.0).abs() < 0.01))
}

/// The observed order of convergence from the three finest of the (l0, value) points: p =
/// ln(|f3 − f2| / |f2 − f1|) / ln(h2 / h1), h1 < h2 < h3 the spacings and f1, f2, f3 their
/// values. Not available with fewer than three points, a value that is not finite, or
/// differences that vanish.
pub fn observed_order(points: &[(f64, f64)]) -> Order {
    let mut p = points.to_vec();
    p.sort_by(|a, b| a.0.total_cmp(&b.0));
    if p.len() < 3 {
        return Err("fewer than 3 resolutions");
    }
    let [(h1, f1), (h2, f2), (_, f3)] = [p[0], p[1], p[2]];
    if ![f1, f2, f3].iter().all(|f| f.is_finite()) {
        return Err("a value is missing");
    }
    let r = h2 / h1;
    if !(r.is_finite() && r > 1.0) {
        return Err("spacings not distinct");
    }
    let (d21, d32) = ((f2 - f1).abs(), (f3 - f2).abs());
    let scale = f1.abs().max(f2.abs()).max(f3.abs());
    let tiny = 1e-12 * scale;
    if d21 <= tiny || d32 <= tiny {
        return Err("differences vanish");
    }
    Ok((d32 / d21).ln() / r.ln())
}

/// The quantities of a case: with a body, `force_y_max`, `p_<sensor>_max` per sensor and
/// `v_down_20ms`; without one, `max_speed_max` and `kinetic_energy_final`; then
/// `p_<probe>_max` per pressure probe.
pub fn quantities(case: &Case) -> Vec<Quantity> {
    let q = |name: String, unit| Quantity { name, unit };
    let mut out = Vec::new();
    if let Some(b) = case.body.first() {
        out.push(q("force_y_max".into(), "N/m"));
        for s in &b.sensor {
            out.push(q(format!("p_{}_max", s.name), "Pa"));
        }
        out.push(q(
            format!("v_down_{}ms", (VELOCITY_DELAY * 1e3).round()),
            "m/s",
        ));
        if constant_speed(b).is_some() {
            let [a, b] = COEFFICIENT_WINDOW;
            out.push(q(
                format!("force_coefficient_{:.0}_{:.0}ms", a * 1e3, b * 1e3),
                "1",
            ));
        }
    } else {
        out.push(q("max_speed_max".into(), "m/s"));
        out.push(q("kinetic_energy_final".into(), "J/m"));
    }
    for p in &case.output.probe {
        out.push(q(format!("p_{}_max", p.name), "Pa"));
    }
    out
}

/// The largest value of a column (NaN when missing or empty).
fn column_max(t: &Table, name: &str) -> f64 {
    t.column(name)
        .and_then(|c| c.iter().copied().filter(|v| v.is_finite()).reduce(f64::max))
        .unwrap_or(f64::NAN)
}

/// The values of the [`quantities`] of `case` from a run's `series.csv` and entry time.
pub fn measure(case: &Case, series: &Table, t_entry: Option<f64>) -> Vec<f64> {
    let mut out = Vec::new();
    if let Some(b) = case.body.first() {
        out.push(column_max(series, "force_y"));
        for s in &b.sensor {
            out.push(column_max(series, &format!("p_{}", s.name)));
        }
        let v = match (t_entry, series.column("t"), series.column("body_vy")) {
            (Some(te), Some(t), Some(vy)) => -value_at(t, vy, te + VELOCITY_DELAY),
            _ => f64::NAN,
        };
        out.push(v);
        if let Some(speed) = constant_speed(b) {
            out.push(
                match (t_entry, series.column("t"), series.column("force_y")) {
                    (Some(te), Some(t), Some(f)) => {
                        force_coefficient(t, f, te, case.physics.density, speed)
                    }
                    _ => f64::NAN,
                },
            );
        }
    } else {
        out.push(column_max(series, "max_speed"));
        out.push(
            series
                .column("kinetic_energy")
                .and_then(|c| c.last().copied())
                .unwrap_or(f64::NAN),
        );
    }
    for p in &case.output.probe {
        out.push(column_max(series, &format!("p_{}", p.name)));
    }
    out
}

/// The directory of the run at spacing `l0`: `out/l0_<l0>`.
pub fn run_dir(out: &Path, l0: f64) -> PathBuf {
    out.join(format!("l0_{l0}"))
}

/// Runs `case` at every spacing of `opts.l0` (see the module documentation), writes
/// `convergence.csv` and `convergence.png` into `opts.out` and returns the study. A run that
/// fails is reported on stderr and in the table, and the study goes on; check
/// [`Study::failed`].
pub fn convergence(case: &Case, opts: &ConvergenceOptions) -> Result<Study, StudyError> {
    let input = StudyError::Input;
    if opts.l0.is_empty() {
        return Err(input("--l0 needs at least one spacing".into()));
    }
    for (k, &h) in opts.l0.iter().enumerate() {
        if !(h.is_finite() && h > 0.0) {
            return Err(input(format!("--l0: spacings must be positive (got {h})")));
        }
        if opts.l0[..k].contains(&h) {
            return Err(input(format!("--l0: {h} is given twice")));
        }
    }
    // Every case and directory is checked before the first run.
    let mut cases = Vec::new();
    for &h in &opts.l0 {
        let mut c = case.clone();
        c.output.frames = false;
        c.apply(&Overrides {
            l0: Some(h),
            dt: opts.dt,
            end_time: opts.end_time,
        })
        .map_err(|e| input(format!("l0 = {h}: {e}")))?;
        let dir = run_dir(&opts.out, h);
        let non_empty = std::fs::read_dir(&dir).is_ok_and(|mut d| d.next().is_some());
        if non_empty && !opts.force {
            return Err(input(format!(
                "output directory {} is not empty (use --force to overwrite)",
                dir.display()
            )));
        }
        cases.push((h, c, dir));
    }
    let quantities = quantities(case);
    let n = cases.len();
    let mut runs = Vec::new();
    for (k, (h, c, dir)) in cases.into_iter().enumerate() {
        runs.push(run_one(k, n, h, c, dir, &quantities, opts));
    }
    let points =
        |q: usize| -> Vec<(f64, f64)> { runs.iter().map(|r| (r.l0, r.values[q])).collect() };
    let orders: Vec<Order> = (0..quantities.len())
        .map(|q| observed_order(&points(q)))
        .collect();
    let ratio = refinement_ratio(&opts.l0);
    let study = Study {
        case: case.name.clone(),
        quantities,
        runs,
        orders,
        ratio: ratio.map(|r| r.0),
        constant_ratio: ratio.is_none_or(|r| r.1),
        csv: opts.out.join(CSV_NAME),
        png: opts.out.join(PNG_NAME),
    };
    let out_err = |p: &Path, e: std::io::Error| {
        StudyError::Output(format!("cannot write {}: {e}", p.display()))
    };
    std::fs::create_dir_all(&opts.out).map_err(|e| out_err(&opts.out, e))?;
    let csv = csv_text(
        &study,
        opts.dt.unwrap_or(case.time.dt_max()),
        opts.end_time.unwrap_or(case.time.end),
    );
    write_atomic(&study.csv, csv.as_bytes()).map_err(|e| out_err(&study.csv, e))?;
    chart(&study)
        .render()
        .save(&study.png)
        .map_err(StudyError::Output)?;
    Ok(study)
}

/// Makes run `k` of `n` and measures it; a failure (an error or a panic) is recorded.
fn run_one(
    k: usize,
    n: usize,
    h: f64,
    case: Case,
    dir: PathBuf,
    quantities: &[Quantity],
    opts: &ConvergenceOptions,
) -> Resolution {
    let nan = vec![f64::NAN; quantities.len()];
    let mut res = Resolution {
        l0: h,
        dir: dir.clone(),
        fluid_particles: 0,
        t_end: 0.0,
        error: None,
        values: nan.clone(),
    };
    let run_opts = RunOptions {
        out: dir.clone(),
        progress: opts.progress,
        force: opts.force,
        ..Default::default()
    };
    let measured_case = case.clone();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut sim = Simulation::new(case);
        let counts = sim.counts();
        eprintln!(
            "mps convergence: run {}/{n}: l0 = {h} m, {} particles ({} fluid) -> {}",
            k + 1,
            counts.total,
            counts.fluid,
            dir.display()
        );
        let r = sim.run(&run_opts);
        (counts.fluid, sim.time(), sim.t_entry(), r)
    }));
    match outcome {
        Ok((fluid, t, t_entry, result)) => {
            res.fluid_particles = fluid;
            res.t_end = t;
            match result {
                Ok(_) => match Table::read(&dir.join("series.csv")) {
                    Ok(series) => res.values = measure(&measured_case, &series, t_entry),
                    Err(e) => res.error = Some(e),
                },
                Err(e) => res.error = Some(e),
            }
        }
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown cause".into());
            res.error = Some(format!("the run panicked: {msg}"));
        }
    }
    match &res.error {
        Some(e) => eprintln!("mps convergence: run at l0 = {h} failed: {e}"),
        None if opts.plots => {
            if let Err(e) = plot::plot_run(&dir) {
                eprintln!("warning: plotting the run at l0 = {h} failed: {e}");
            }
        }
        None => {}
    }
    res
}

/// The text of `convergence.csv`: a comment line, the header, one row per run (coarsest
/// first), a comment per failed run, and the row `order` with p per quantity (`n/a` where
/// there is none) after a comment naming the resolutions used.
fn csv_text(study: &Study, dt: f64, end: f64) -> String {
    let fine = study.finest_first();
    let l0s: Vec<String> = fine.iter().rev().map(|r| format!("{}", r.l0)).collect();
    let mut s = format!(
        "# convergence study of {}: l0 = {} m; dt = {dt} s; end time {end} s\n",
        study.case,
        l0s.join(", ")
    );
    let mut header = vec!["l0", "n_fluid", "t_end"];
    header.extend(study.quantities.iter().map(|q| q.name.as_str()));
    s += &header.join(",");
    s.push('\n');
    for r in fine.iter().rev() {
        let mut row = vec![
            format!("{}", r.l0),
            r.fluid_particles.to_string(),
            format!("{}", r.t_end),
        ];
        row.extend(r.values.iter().map(|v| format!("{v}")));
        s += &row.join(",");
        s.push('\n');
    }
    for r in fine.iter().rev() {
        if let Some(e) = &r.error {
            let _ = writeln!(s, "# run at l0 = {} failed: {}", r.l0, one_line(e));
        }
    }
    let _ = writeln!(
        s,
        "# order: p = ln(|f3 - f2| / |f2 - f1|) / ln(r), {}",
        study.order_source()
    );
    let mut row = vec!["order".to_string(), String::new(), String::new()];
    row.extend(study.orders.iter().map(|o| match o {
        Ok(p) => format!("{p}"),
        Err(_) => "n/a".to_string(),
    }));
    s += &row.join(",");
    s.push('\n');
    s
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The chart of `convergence.png`: each quantity divided by its value at the finest
/// resolution that has one, against l0 on a logarithmic axis, dots at the runs.
pub fn chart(study: &Study) -> Chart {
    let mut c = Chart::new(
        &format!("{}: convergence with particle spacing", study.case),
        "l0 (m)",
        "value / value at the finest l0",
    );
    c.x_log = true;
    c.point_markers = true;
    c.width = plot::CHART_WIDTH;
    c.height = plot::CHART_HEIGHT;
    let fine = study.finest_first();
    for (q, quantity) in study.quantities.iter().enumerate() {
        let reference = fine
            .iter()
            .map(|r| r.values[q])
            .find(|v| v.is_finite() && *v != 0.0);
        let points: Vec<(f64, f64)> = fine
            .iter()
            .rev()
            .map(|r| (r.l0, reference.map_or(f64::NAN, |f| r.values[q] / f)))
            .collect();
        let label = format!(
            "{} (finest {} {}, p {})",
            quantity.name,
            reference.map_or("n/a".into(), significant),
            quantity.unit,
            match study.orders[q] {
                Ok(p) => format!("= {p:.2}"),
                Err(_) => "n/a".into(),
            }
        );
        c.push(&label, points);
    }
    headroom_for_legend(&mut c);
    c
}

/// Extends the vertical range upwards so that the legend fits above the data (in one of the
/// top corners) instead of hiding points.
fn headroom_for_legend(c: &mut Chart) {
    let ys: Vec<f64> = c
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .filter(|y| y.is_finite())
        .collect();
    let (Some(lo), Some(hi)) = (
        ys.iter().copied().reduce(f64::min),
        ys.iter().copied().reduce(f64::max),
    ) else {
        return;
    };
    let span = if hi - lo > 1e-9 * hi.abs().max(1.0) {
        hi - lo
    } else {
        0.1 * hi.abs().max(1.0)
    };
    let area_h = c.axes().area.height().max(1) as f64;
    let free = ((c.legend_size().1 + 30) as f64 / area_h).min(0.6);
    let top = hi + span * free / (1.0 - free);
    let s = plot::Scale::auto(lo - 0.05 * span, top, 6);
    c.y_range = Some((s.lo, s.hi));
}
