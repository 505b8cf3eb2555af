//! Overlaying one column of several runs, with a reference series and theory lines.

use crate::body::{Section, wall_layer};
use crate::io::case::Case;
use crate::post::data::{Run, Table};
use crate::post::plot::{BLACK, Chart, Line, LineStyle, MARKER, Rgb, quantity};
use crate::post::theory::{Circle, Entry, Wedge};
use std::fs;
use std::path::{Path, PathBuf};

/// Choices of [`compare`].
#[derive(Clone, Debug)]
pub struct CompareOptions {
    /// Output PNG.
    pub out: PathBuf,
    /// Column of `series.csv`; `None` means −body_vy when every run has a body, else
    /// `max_speed`.
    pub column: Option<String>,
    /// A CSV to overlay: first column time, second the value, in the plotted units.
    pub reference: Option<PathBuf>,
    /// Overlay theory for the first run's body ([`crate::post::theory`]): for `force_y`, a
    /// wedge's Wagner and generalized Wagner F = C ρ V³ t at its entry velocity, or a circle's
    /// slamming force by Wagner, von Kármán and Campbell & Weynberg; for the body velocity, the
    /// free-fall momentum theories of Wagner and von Kármán for the first run; for a sensor's
    /// `p_` column of an untilted wedge at constant velocity, generalized Wagner's pressure
    /// there.
    pub theory: bool,
    /// Show only the first `window` seconds (after entry when every run has one).
    pub window: Option<f64>,
}

impl Default for CompareOptions {
    fn default() -> Self {
        CompareOptions {
            out: PathBuf::from("compare.png"),
            column: None,
            reference: None,
            theory: false,
            window: None,
        }
    }
}

/// Legend labels: the case names, with the directory name added where cases repeat.
fn run_labels(runs: &[Run]) -> Vec<String> {
    runs.iter()
        .map(|r| {
            if runs.iter().filter(|o| o.case == r.case).count() > 1 {
                let d = r
                    .dir
                    .file_name()
                    .map_or(String::new(), |n| n.to_string_lossy().into());
                format!("{} ({d})", r.case)
            } else {
                r.case.clone()
            }
        })
        .collect()
}

/// The chart [`compare`] draws. When every run has an entry time the horizontal axis is the
/// time after entry and only rows after entry are shown; otherwise it is t.
pub fn compare_chart(dirs: &[PathBuf], opts: &CompareOptions) -> Result<Chart, String> {
    if dirs.is_empty() {
        return Err("no run directories to compare".into());
    }
    let runs: Vec<Run> = dirs
        .iter()
        .map(|d| Run::load(d))
        .collect::<Result<_, _>>()?;
    let (column, sign) = match &opts.column {
        Some(c) => (c.clone(), 1.0),
        None if runs.iter().all(Run::has_body) => ("body_vy".to_string(), -1.0),
        None => ("max_speed".to_string(), 1.0),
    };
    let sensor_column = column.starts_with("p_");
    if opts.theory && column != "force_y" && column != "body_vy" && !sensor_column {
        return Err(format!(
            "--theory draws Wagner forces, free-fall velocities or a sensor's pressure and needs --column force_y, the body velocity or a sensor's p_ column (not {column})"
        ));
    }
    let from_entry = runs.iter().all(|r| r.t_entry.is_some());
    let (mut y_label, scale) = quantity(&column);
    if sign < 0.0 {
        y_label = format!("-{y_label}");
    }
    let x_label = if from_entry {
        "t - t_entry (s)"
    } else {
        "t (s)"
    };
    let what = if sign < 0.0 {
        format!("-{column}")
    } else {
        column.clone()
    };
    let mut chart = Chart::new(&format!("{what} of {} runs", runs.len()), x_label, &y_label);
    for (run, label) in runs.iter().zip(run_labels(&runs)) {
        if run.series.column(&column).is_none() {
            return Err(format!(
                "{}: series.csv has no column '{column}'",
                run.dir.display()
            ));
        }
        let (shift, from) = match (from_entry, run.t_entry) {
            (true, Some(t)) => (t, 0.0),
            _ => (0.0, f64::MIN),
        };
        chart.push(&label, run.points(&column, sign * scale, shift, from));
    }
    if let Some(path) = &opts.reference {
        chart.lines.push(reference_line(path)?);
    }
    if opts.theory && column == "body_vy" {
        chart
            .lines
            .extend(free_fall_theory(&runs[0], opts.window, -sign)?);
    } else if opts.theory && sensor_column {
        let t_max = opts.window.unwrap_or_else(|| chart_end(&chart));
        chart
            .lines
            .push(sensor_theory(&runs[0], &column, t_max, scale)?);
    } else if opts.theory {
        let t_max = chart
            .lines
            .iter()
            .flat_map(|l| l.points.iter().map(|p| p.0))
            .fold(0.0f64, f64::max);
        let t_max = opts.window.unwrap_or(t_max);
        let (_, entry) = run_entry(&runs[0])?;
        chart.lines.extend(match entry {
            Entry::Wedge(w) => wedge_force_lines(&w, t_max),
            Entry::Circle(c) => circle_force_lines(&c, t_max),
        });
    }
    if let Some(w) = opts.window {
        let start = if from_entry {
            0.0
        } else {
            runs.iter()
                .flat_map(|r| r.t().first().copied())
                .fold(f64::MAX, f64::min)
        };
        chart.x_range = Some((start.min(w), w.max(start)));
    }
    Ok(chart)
}

/// The last time of the chart's lines.
fn chart_end(chart: &Chart) -> f64 {
    chart
        .lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.0))
        .fold(0.0f64, f64::max)
}

/// Generalized Wagner's pressure at a sensor of a wedge entering at a prescribed constant
/// velocity ([`Wedge::generalized_wagner_pressure`]), averaged as the sensor averages: over the
/// outline points of the body's wall particles within its radius
/// (`body::RigidBody::sensor_reading`), to `t_max` after entry, times `scale` (the plotted
/// unit).
fn sensor_theory(run: &Run, column: &str, t_max: f64, scale: f64) -> Result<Line, String> {
    let need = |what: &str| format!("--theory for {column} needs {what}");
    let (case, _) = run_entry(run)?;
    let wedge = Wedge::at_constant_velocity(&case)
        .filter(|_| case.body.len() == 1)
        .ok_or_else(|| need("one untilted wedge at a prescribed constant velocity"))?;
    let spec = &case.body[0];
    let name = &column["p_".len()..];
    let l0 = case.particles.l0;
    let section = Section::of(spec, l0).map_err(|e| need(&format!("a valid body ({e})")))?;
    let sensors = section
        .sensors(spec.shape, &spec.sensor, l0)
        .map_err(|e| need(&format!("valid sensors ({e})")))?;
    let sensor = spec
        .sensor
        .iter()
        .zip(&sensors)
        .find(|(s, _)| s.name == name)
        .map(|(_, s)| s)
        .ok_or_else(|| need(&format!("a sensor named {name} in the case")))?;
    let xs: Vec<f64> = wall_layer(&section.outline, spec.wall_layer.depth(l0), l0)
        .ok_or_else(|| need("a section with room for its wall layer"))?
        .iter()
        .filter(|e| (e.surface - sensor.local).norm() <= sensor.radius)
        .map(|e| (e.surface - section.keel).x)
        .collect();
    if xs.is_empty() {
        return Err(need("outline points within the sensor's radius"));
    }
    let n = 1000;
    let points = (1..=n)
        .map(|k| {
            let t = t_max * k as f64 / n as f64;
            let p: f64 = xs
                .iter()
                .map(|&x| wedge.generalized_wagner_pressure(x, t))
                .sum::<f64>()
                / xs.len() as f64;
            (t, scale * p)
        })
        .collect();
    Ok(Line {
        label: format!("generalized Wagner at {name}"),
        points,
        color: BLACK,
        style: LineStyle::Dashed,
    })
}

/// Wagner's and generalized Wagner's force on a wedge at constant velocity, F = C ρ V³ t, to
/// `t_max` after entry.
fn wedge_force_lines(wedge: &Wedge, t_max: f64) -> Vec<Line> {
    [
        ("Wagner", wedge.wagner_force_coefficient(), BLACK),
        (
            "generalized Wagner",
            wedge.generalized_wagner_force_coefficient(),
            MARKER,
        ),
    ]
    .into_iter()
    .map(|(name, c, color)| Line {
        label: format!("{name}: F = {c:.1} rho V^3 t"),
        points: vec![(0.0, 0.0), (t_max, wedge.force(c, t_max))],
        color,
        style: LineStyle::Dashed,
    })
    .collect()
}

/// The slamming force on a circular cylinder at constant velocity, F = C_s ½ρV²D at the
/// penetration s = V t, to `t_max` after entry: Wagner's C_s = 2π, von Kármán's π(1 − s/R)
/// and Campbell & Weynberg's experimental fit (to s = D).
fn circle_force_lines(c: &Circle, t_max: f64) -> Vec<Line> {
    let n = 200;
    let ts = (0..=n).map(move |k| t_max * k as f64 / n as f64);
    let curve = |f: &dyn Fn(f64) -> Option<f64>| -> Vec<(f64, f64)> {
        ts.clone()
            .filter_map(|t| f(c.velocity * t).map(|cs| (t, c.force(cs))))
            .collect()
    };
    vec![
        Line {
            label: "Wagner: C_s = 2 pi".into(),
            points: vec![
                (0.0, c.force(c.wagner_slamming())),
                (t_max, c.force(c.wagner_slamming())),
            ],
            color: BLACK,
            style: LineStyle::Dashed,
        },
        Line {
            label: "von Karman: C_s = pi (1 - s/R)".into(),
            points: curve(&|s| Some(c.von_karman_slamming(s))),
            color: MARKER,
            style: LineStyle::Dashed,
        },
        Line {
            label: "Campbell & Weynberg (1980), experiment fit".into(),
            points: curve(&|s| c.campbell_weynberg_slamming(s)),
            color: BLACK,
            style: LineStyle::Solid,
        },
    ]
}

/// Free-fall water entry by momentum theory ([`Entry::free_fall_velocity`]): before the
/// wetted half-width reaches the body's widest point, d((M + m_a)V)/dt = M g with the added
/// mass m_a = ½ρπc², so V = (V₀ + g t)/(1 + ρπc²/(2M)), t after entry, V₀ the entry velocity,
/// c the wetted half-width from the keel's penetration ζ by Wagner and by von Kármán (a wedge:
/// ζ π/(2 tan β) and ζ/tan β; a circle: 2√(Rζ) and √(2Rζ − ζ²)), each drawn until c reaches
/// half the breadth (the wedge's chines) or the radius. The penetration is the run's own
/// `keel_y` below the calm surface, so the lines are the theory for the motion the run
/// computed; a wedge is taken as symmetric (its dead-rise β, not the tilted sides). `sign` = 1
/// draws the downward speed V, −1 the velocity body_vy = −V.
fn free_fall_theory(run: &Run, window: Option<f64>, sign: f64) -> Result<Vec<Line>, String> {
    let need = |what: &str| {
        format!(
            "--theory for the body velocity needs {what} in {}",
            run.dir.display()
        )
    };
    let (case, entry) = run_entry(run)?;
    let te = run
        .t_entry
        .ok_or_else(|| need("t_entry and v_entry in summary.json"))?;
    let keel = run
        .series
        .column("keel_y")
        .ok_or_else(|| need("a keel_y column in series.csv"))?;
    let (g, surface) = (case.physics.gravity, case.surface_level());
    let half = match entry {
        Entry::Wedge(_) => case
            .body
            .first()
            .and_then(|b| b.breadth)
            .map_or(0.0, |b| 0.5 * b),
        Entry::Circle(c) => c.radius,
    };
    let end = window.unwrap_or(f64::MAX);
    let mut lines = Vec::new();
    /// A theory's wetted half-width at a penetration.
    type HalfWidth = fn(&Entry, f64) -> f64;
    let half_widths: [(&str, HalfWidth, Rgb); 2] = [
        ("Wagner", Entry::wagner_half_width, BLACK),
        ("von Karman", Entry::von_karman_half_width, MARKER),
    ];
    let widest = match entry {
        Entry::Wedge(_) => "to chine wetting",
        Entry::Circle(_) => "to the widest point",
    };
    for (name, half_width, color) in half_widths {
        let points = run
            .t()
            .iter()
            .zip(keel)
            .filter(|(t, _)| **t >= te && **t - te <= end)
            .map(|(t, y)| (t - te, half_width(&entry, (surface - y).max(0.0))))
            .take_while(|&(_, c)| c < half)
            .map(|(t, c)| {
                (
                    t,
                    sign * entry.free_fall_velocity(entry.velocity() + g * t, c),
                )
            })
            .collect();
        lines.push(Line {
            label: format!("{name} momentum theory ({widest})"),
            points,
            color,
            style: LineStyle::Dashed,
        });
    }
    Ok(lines)
}

/// The case of `run` (its `case.toml`) and the entry theory of its body, with the entry
/// velocity the run measured (`summary.json` `v_entry`).
fn run_entry(run: &Run) -> Result<(Case, Entry), String> {
    let need = |what: &str| format!("--theory needs {what} in {}", run.dir.display());
    let case = Case::load(&run.dir.join("case.toml").to_string_lossy())
        .map_err(|e| format!("{} ({e})", need("a readable case.toml")))?;
    if case.body.is_empty() {
        return Err(need("a [body] in case.toml"));
    }
    let v = run
        .v_entry
        .ok_or_else(|| need("t_entry and v_entry in summary.json"))?;
    let entry = Entry::from_case(&case, Some(v))
        .map_err(|e| format!("{} ({e})", need("a wedge or a circle")))?;
    Ok((case, entry))
}

/// The reference CSV as a black line labelled with its file stem.
fn reference_line(path: &Path) -> Result<Line, String> {
    let t = Table::read(path)?;
    if t.columns.len() < 2 {
        return Err(format!(
            "{}: needs two columns (time, value)",
            path.display()
        ));
    }
    if t.rows() == 0 {
        return Err(format!("{}: no numeric rows", path.display()));
    }
    let label = path
        .file_stem()
        .map_or("reference".into(), |s| s.to_string_lossy().into_owned());
    Ok(Line {
        label,
        points: t.data[0]
            .iter()
            .copied()
            .zip(t.data[1].iter().copied())
            .collect(),
        color: BLACK,
        style: LineStyle::Solid,
    })
}

/// Overlays one column of the runs in `dirs` (see [`compare_chart`]) and writes the chart to
/// `opts.out`; returns its path.
pub fn compare(dirs: &[PathBuf], opts: &CompareOptions) -> Result<PathBuf, String> {
    let chart = compare_chart(dirs, opts)?;
    if let Some(parent) = opts.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent)
            .map_err(|e| format!("cannot create {}: {e}", parent.display()))?;
    }
    chart.render().save(&opts.out)?;
    Ok(opts.out.clone())
}
