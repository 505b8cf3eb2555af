//! `mps plot` and `mps compare`: figures from runs already written.

use super::{Outcome, positive, usage};
use std::path::PathBuf;

// The arguments of `mps plot`.
#[derive(clap::Args)]
pub struct PlotArgs {
    /// Output directory of a run.
    dir: PathBuf,
    /// Snapshot times after entry (ms), comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [5.0, 10.0, 15.0, 20.0])]
    times: Vec<f64>,
    /// Length of the enlarged velocity window after entry (s).
    #[arg(long, default_value_t = 0.035)]
    window: f64,
}

// The arguments of `mps compare`.
#[derive(clap::Args)]
pub struct CompareArgs {
    /// Output directories of the runs.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Output PNG.
    #[arg(long, default_value = "compare.png")]
    out: PathBuf,
    /// Column to plot (default: -body_vy for body runs, else max_speed).
    #[arg(long)]
    column: Option<String>,
    /// CSV to overlay: header row, first column time (s), second the value in plotted units.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Overlay theory: Wagner and generalized-Wagner forces (with --column force_y), the
    /// free-fall momentum theories of Wagner and von Karman (with the body velocity), or
    /// generalized Wagner's pressure at a sensor (with --column p_<sensor>, a wedge at constant
    /// velocity).
    #[arg(long)]
    theory: bool,
    /// Show only the first WINDOW seconds (after entry when known).
    #[arg(long)]
    window: Option<f64>,
}

/// Redraws a run's plots and snapshots, printing the files written.
pub fn plot(a: PlotArgs) -> Outcome {
    if !positive(a.window) || a.times.iter().any(|t| !t.is_finite()) {
        return Err(usage("--window must be positive and --times finite".into()));
    }
    let opts = mps::post::plot::PlotOptions {
        window: a.window,
        snapshot_times: a.times.iter().map(|ms| ms * 1e-3).collect(),
        ..Default::default()
    };
    for f in mps::post::plot::plot_run_with(&a.dir, &opts).map_err(usage)? {
        println!("{}", f.display());
    }
    Ok(())
}

/// Overlays one column of several runs, printing the file written.
pub fn compare(a: CompareArgs) -> Outcome {
    if a.window.is_some_and(|w| !positive(w)) {
        return Err(usage("--window must be positive".into()));
    }
    let opts = mps::post::plot::CompareOptions {
        out: a.out,
        column: a.column,
        reference: a.reference,
        theory: a.theory,
        window: a.window,
    };
    let f = mps::post::plot::compare(&a.dirs, &opts).map_err(usage)?;
    println!("{}", f.display());
    Ok(())
}
