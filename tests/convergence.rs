//! The convergence study (`mps convergence`) and the benchmark sweep's report: the study's
//! runs, table and figure, its refusals, and the sweep's table and log-log figure.

mod common;

use common::{read_png, temp_dir};
use mps::io::case::Case;
use mps::post::convergence::{self, ConvergenceOptions, StudyError};
use mps::post::plot::{self, PALETTE, Rgb};
use std::fs;

// ------------------------------------------------------------------------------------------
// Convergence studies
// ------------------------------------------------------------------------------------------

#[test]
fn convergence_study_of_a_coarse_dam_break() {
    let dir = temp_dir("convergence");
    let case = Case::load("dambreak").unwrap();
    let l0 = vec![0.0146, 0.0097, 0.0073];
    let opts = ConvergenceOptions {
        out: dir.clone(),
        l0: l0.clone(),
        dt: Some(0.0005),
        end_time: Some(0.02),
        plots: true,
        ..Default::default()
    };
    let study = convergence::convergence(&case, &opts).unwrap();
    assert_eq!(study.failed(), 0);
    let names: Vec<&str> = study.quantities.iter().map(|q| q.name.as_str()).collect();
    assert_eq!(names, ["max_speed_max", "kinetic_energy_final"]);

    // The table: a row per l0 (coarsest first) of finite numbers, then the order row.
    let text = fs::read_to_string(dir.join("convergence.csv")).unwrap();
    let t = plot::Table::parse(&text).unwrap();
    assert_eq!(
        t.columns,
        [
            "l0",
            "n_fluid",
            "t_end",
            "max_speed_max",
            "kinetic_energy_final"
        ]
    );
    assert_eq!(t.rows(), 3);
    assert_eq!(t.column("l0").unwrap(), l0);
    assert!(t.data.iter().flatten().all(|v| v.is_finite()), "{text}");
    let n = t.column("n_fluid").unwrap();
    assert!(n[0] < n[1] && n[1] < n[2], "finer runs have more particles");
    assert!(
        t.column("t_end")
            .unwrap()
            .iter()
            .all(|t| (t - 0.02).abs() < 1e-9)
    );
    assert!(t.column("max_speed_max").unwrap().iter().all(|v| *v > 0.0));
    let order = text.lines().find(|l| l.starts_with("order,")).unwrap();
    let fields: Vec<&str> = order.split(',').collect();
    assert_eq!(fields.len(), t.columns.len());
    for (k, o) in study.orders.iter().enumerate() {
        let points: Vec<(f64, f64)> = l0.iter().copied().zip(t.data[3 + k].clone()).collect();
        assert_eq!(*o, convergence::observed_order(&points));
        match o {
            Ok(p) => assert_eq!(fields[3 + k].parse::<f64>().unwrap(), *p),
            Err(_) => assert_eq!(fields[3 + k], "n/a"),
        }
    }
    let report = study.report();
    assert!(report.contains("observed order") && report.contains("max_speed_max"));

    // The chart: a valid PNG of the chart's size, a log axis over l0, one line per quantity.
    let img = read_png(&dir.join("convergence.png"));
    assert_eq!(
        (img.width, img.height),
        (plot::CHART_WIDTH, plot::CHART_HEIGHT)
    );
    let chart = convergence::chart(&study);
    assert!(chart.x_log && chart.lines.len() == 2);
    assert_eq!(img.rgb, chart.render().rgb());
    let axes = chart.axes();
    assert!(axes.x.log && axes.x.lo <= 0.0073 && axes.x.hi >= 0.0146);
    // The finest point of each line is at 1 (values relative to the finest run), drawn.
    for (k, line) in chart.lines.iter().enumerate() {
        let &(x, y) = line.points.last().unwrap();
        assert_eq!((x, y), (0.0073, 1.0));
        let (px, py) = axes.pixel(x, y);
        assert!(
            [PALETTE[0], PALETTE[1]].contains(&img.pixel(px, py)),
            "line {k}"
        );
    }

    // Each run's usual outputs, without frames.
    for h in &l0 {
        let run = convergence::run_dir(&dir, *h);
        for f in [
            "case.toml",
            "series.csv",
            "summary.json",
            "plots/max_speed.png",
        ] {
            assert!(run.join(f).is_file(), "{}", run.join(f).display());
        }
        assert!(!run.join("frames").exists());
        let c = Case::load(run.join("case.toml").to_str().unwrap()).unwrap();
        assert_eq!(
            (c.particles.l0, c.time.dt_max(), c.time.end),
            (*h, 0.0005, 0.02)
        );
    }

    // Again into the same directory: refused before any run, unless forced.
    let again = convergence::convergence(&case, &opts).unwrap_err();
    assert!(
        matches!(&again, StudyError::Input(m) if m.contains("not empty")),
        "{again}"
    );
    assert_eq!(again.exit_status(), 2);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn l0_lists_orders_and_interpolation() {
    assert_eq!(
        convergence::parse_l0_list("0.02, 0.01,0.005").unwrap(),
        [0.02, 0.01, 0.005]
    );
    for bad in [
        "",
        " ",
        "0.02,abc",
        "0.02,,0.01",
        "0",
        "-0.01",
        "0.01,0.01",
        "inf",
        "nan",
    ] {
        let e = convergence::parse_l0_list(bad).unwrap_err();
        assert!(e.starts_with("--l0") && !e.contains('\n'), "{bad:?}: {e}");
    }
    // f = 1 + 3 h^2: second order, whatever the order the points come in.
    let f = |h: f64| 1.0 + 3.0 * h * h;
    let pts: Vec<(f64, f64)> = [0.01, 0.04, 0.02, 0.08]
        .iter()
        .map(|&h| (h, f(h)))
        .collect();
    let p = convergence::observed_order(&pts).unwrap();
    assert!((p - 2.0).abs() < 1e-9, "{p}");
    assert!(convergence::observed_order(&pts[..2]).is_err());
    let flat = [(0.01, 5.0), (0.02, 5.0), (0.04, 5.0)];
    assert_eq!(
        convergence::observed_order(&flat),
        Err("differences vanish")
    );
    let missing = [(0.01, f64::NAN), (0.02, 1.0), (0.04, 2.0)];
    assert!(convergence::observed_order(&missing).is_err());
    assert_eq!(
        convergence::refinement_ratio(&[0.04, 0.02, 0.01]),
        Some((2.0, true))
    );
    assert_eq!(
        convergence::refinement_ratio(&[0.0146, 0.0097, 0.0073]).map(|r| r.1),
        Some(false)
    );
    // Interpolation in a series; NaN outside it.
    let t = [0.0, 0.1, 0.2];
    let v = [1.0, 3.0, 7.0];
    assert_eq!(convergence::value_at(&t, &v, 0.15), 5.0);
    assert_eq!(convergence::value_at(&t, &v, 0.2), 7.0);
    assert!(convergence::value_at(&t, &v, 0.25).is_nan());
    assert!(convergence::value_at(&[], &[], 0.0).is_nan());
}

#[test]
fn body_quantities_come_from_the_series() {
    let case = Case::load("wedge-tilt0").unwrap();
    let names: Vec<String> = convergence::quantities(&case)
        .into_iter()
        .map(|q| q.name)
        .collect();
    assert_eq!(
        names,
        [
            "force_y_max",
            "p_S1_max",
            "p_S2_max",
            "p_R1_max",
            "p_R2_max",
            "v_down_20ms"
        ]
    );
    let mut csv = "t,force_y,body_vy,p_S1,p_S2,p_R1,p_R2\n".to_string();
    for k in 1..=100 {
        let t = k as f64 * 0.001;
        csv += &format!(
            "{t},{},{},{},{},{},{}\n",
            1000.0 * (t * 40.0).sin(),
            -(3.0 - 10.0 * t),
            1e5 * t,
            2e5 * t,
            -1.0,
            0.0
        );
    }
    let series = plot::Table::parse(&csv).unwrap();
    let v = convergence::measure(&case, &series, Some(0.05));
    assert!((v[0] - 1000.0).abs() < 1.0, "peak force {}", v[0]);
    assert_eq!(v[1..5], [1e4, 2e4, -1.0, 0.0]);
    assert!((v[5] - (3.0 - 10.0 * 0.07)).abs() < 1e-9, "{}", v[5]);
    // The series ends before entry + 20 ms, or there was no entry: NaN.
    assert!(convergence::measure(&case, &series, Some(0.09))[5].is_nan());
    assert!(convergence::measure(&case, &series, None)[5].is_nan());
}

/// A body at constant velocity adds its force coefficient F/(ρV³t), the mean over 5–25 ms
/// after entry: exact for a force growing as C ρ V³ t, blind to the steps outside the window.
#[test]
fn constant_velocity_adds_the_force_coefficient() {
    let case = Case::load("wedge-constant-velocity").unwrap();
    let names: Vec<String> = convergence::quantities(&case)
        .into_iter()
        .map(|q| q.name)
        .collect();
    assert_eq!(names.last().unwrap(), "force_coefficient_5_25ms");
    let (rho, v) = (case.physics.density, 3.13);
    let te = 0.01;
    let mut csv = "t,force_y,body_vy,p_S1,p_S2,p_R1,p_R2\n".to_string();
    for k in 1..=400 {
        let t = k as f64 * 1e-4;
        let s = t - te;
        // 16.7 ρV³s inside the window, a spike of a million times that outside it.
        let f = if (0.005..=0.025).contains(&s) {
            16.7 * rho * v * v * v * s
        } else {
            1e6 * rho * v * v * v
        };
        csv += &format!("{t},{f},{},0,0,0,0\n", -v);
    }
    let series = plot::Table::parse(&csv).unwrap();
    let c = *convergence::measure(&case, &series, Some(te))
        .last()
        .unwrap();
    assert!((c - 16.7).abs() < 1e-9, "force coefficient {c}");
    assert!(
        convergence::measure(&case, &series, None)
            .last()
            .unwrap()
            .is_nan()
    );
    // A free body has no such quantity.
    let free = Case::load("wedge-tilt0").unwrap();
    assert!(
        !convergence::quantities(&free)
            .iter()
            .any(|q| q.name.starts_with("force_coefficient"))
    );
}

#[test]
fn convergence_command_refuses_bad_lists_and_reports_failed_runs() {
    let mps = env!("CARGO_BIN_EXE_mps");
    let dir = temp_dir("convergence-cli");
    for bad in ["abc", "0.02,-0.01", "", "0.02,0"] {
        let out = std::process::Command::new(mps)
            .args(["convergence", "dambreak", "--l0", bad, "--out"])
            .arg(dir.join("bad"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains("--l0"), "{err}");
        assert!(!dir.join("bad").exists());
    }
    // A case whose pressure solve cannot converge: every run fails, the study still writes
    // its table, and the status is 3.
    let preset = Case::load("dambreak").unwrap().to_toml();
    let mut case: toml::Table = toml::from_str(&preset).unwrap();
    let p = case["pressure"].as_table_mut().unwrap();
    p.insert("tolerance".into(), toml::Value::Float(1e-300));
    p.insert("max_iterations".into(), toml::Value::Integer(1));
    p.insert("max_failures".into(), toml::Value::Integer(1));
    let file = dir.join("failing.toml");
    fs::write(&file, toml::to_string(&case).unwrap()).unwrap();
    let out = std::process::Command::new(mps)
        .arg("convergence")
        .arg(&file)
        .args([
            "--l0",
            "0.0146,0.0097",
            "--dt",
            "0.0005",
            "--end-time",
            "0.01",
        ])
        .arg("--out")
        .arg(dir.join("study"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("failed"), "{err}");
    let text = fs::read_to_string(dir.join("study/convergence.csv")).unwrap();
    let t = plot::Table::parse(&text).unwrap();
    assert_eq!(t.rows(), 2);
    assert!(
        t.column("max_speed_max")
            .unwrap()
            .iter()
            .all(|v| v.is_nan())
    );
    assert_eq!(text.matches("# run at l0 =").count(), 2, "{text}");
    assert!(dir.join("study/convergence.png").is_file());
    fs::remove_dir_all(&dir).unwrap();
}

/// A benchmark report of `particles` particles on `threads` threads with the given median step.
fn bench_report(particles: usize, threads: usize, median_ms: f64) -> mps::run::bench::BenchReport {
    let json = format!(
        r#"{{"case": "dambreak", "particles": {particles}, "fluid": {particles}, "warmup": 1,
        "steps": 4, "threads": {threads},
        "ms_per_step": {{"neighbors": 1, "operators": 1, "ppe_assembly": 1, "ppe_solve": 1,
        "rest": 1, "total": {median_ms}}},
        "median_step_ms": {median_ms}, "ppe_setup_ms": 0.5, "ppe_iterations": 20.0,
        "ppe_tolerance": 1e-8, "peak_memory_mb": 40.0, "accuracy": null}}"#
    );
    serde_json::from_str(&json).unwrap()
}

#[test]
fn a_sweep_table_gives_growth_and_speed_up_round_by_round() {
    use mps::run::bench::{SweepPoint, SweepRow, sweep_table};
    // Two spacings on 1 and 2 threads, three rounds; N grows ×4. The middle round is a slow
    // spell for the larger case on 2 threads.
    let (n1, n2) = (30_000, 120_000);
    let row = |l0, threads, n, times: &[f64]| SweepRow {
        point: SweepPoint {
            l0: Some(l0),
            threads: Some(threads),
        },
        runs: times.iter().map(|&t| bench_report(n, threads, t)).collect(),
    };
    let rows = vec![
        row(0.01, 1, n1, &[20.0, 22.0, 21.0]),
        row(0.005, 1, n2, &[80.0, 88.0, 84.0]),
        row(0.01, 2, n1, &[11.0, 12.0, 11.5]),
        row(0.005, 2, n2, &[44.0, 96.0, 46.0]),
    ];
    let table = sweep_table(&rows);
    let line = |start: &str| {
        table
            .lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("no line {start}: {table}"))
            .to_string()
    };
    let exp = |a: f64, b: f64| (b / a).ln() / 4f64.ln();
    // 1 thread: every round grows as N, so the range is a point.
    let g1 = line("growth 30000 -> 120000 particles (l0 = 0.005 m, 1 thread)");
    assert!(
        g1.ends_with("N^1.00; round by round N^1.00 to N^1.00, median N^1.00"),
        "{g1}"
    );
    // 2 threads: the medians (11.5 ms, 46 ms) give N^1.00; the rounds 1.00, 1.00 and
    // log4(96/12) = 1.50, whose median is 1.00.
    let g2 = line("growth 30000 -> 120000 particles (l0 = 0.005 m, 2 threads)");
    let want = format!(
        "N^{:.2}; round by round N^{:.2} to N^{:.2}, median N^{:.2}",
        exp(11.5, 46.0),
        exp(11.0, 44.0),
        exp(12.0, 96.0),
        exp(11.5, 46.0)
    );
    assert!(g2.ends_with(&want), "{g2} against {want}");
    // Speed-up of 2 threads over 1 at the larger spacing: 84 / 46 from the medians; the
    // rounds 80/44, 88/96 and 84/46.
    let t = line("threads at l0 = 0.005 m: 2 against 1");
    let want = format!(
        "x{:.2} (median step 84.0 -> 46.0 ms); round by round x{:.2} to x{:.2}, median x{:.2}",
        84.0 / 46.0,
        88.0 / 96.0,
        84.0 / 46.0,
        80.0 / 44.0
    );
    assert!(t.ends_with(&want), "{t} against {want}");
    // One round: the figures from the medians alone.
    let single: Vec<SweepRow> = rows
        .iter()
        .map(|r| SweepRow {
            point: r.point,
            runs: r.runs[..1].to_vec(),
        })
        .collect();
    let table = sweep_table(&single);
    assert!(!table.contains("round by round"), "{table}");
    // Still a growth line per thread count and a speed-up per spacing.
    let starting = |prefix: &str| table.lines().filter(|l| l.starts_with(prefix)).count();
    assert_eq!(
        (starting("growth "), starting("threads at ")),
        (2, 2),
        "{table}"
    );
}

#[test]
fn a_sweep_figure_draws_each_thread_count_against_n_on_log_axes() {
    use mps::run::bench::{SweepPoint, SweepRow, sweep_chart};
    // Two thread counts over three spacings, listed coarse to fine, two rounds each: a line is
    // the median of its rounds at every N, in order of N.
    let cases = [(0.01, 30_000), (0.005, 120_000), (0.0025, 480_000)];
    let mut rows = Vec::new();
    for (threads, per_particle) in [(1, 1.0e-3), (2, 0.55e-3)] {
        for (l0, n) in cases {
            let t = per_particle * n as f64;
            rows.push(SweepRow {
                point: SweepPoint {
                    l0: Some(l0),
                    threads: Some(threads),
                },
                runs: vec![
                    bench_report(n, threads, t),
                    bench_report(n, threads, 1.2 * t),
                ],
            });
        }
    }
    let chart = sweep_chart(&rows);
    assert!(chart.x_log && chart.y_log && chart.point_markers);
    let labels: Vec<&str> = chart.lines.iter().map(|l| l.label.as_str()).collect();
    assert_eq!(labels, ["proportional to N", "1 thread", "2 threads"]);
    assert!(chart.title.contains("dambreak"), "{}", chart.title);
    for (k, per_particle) in [(1, 1.0e-3), (2, 0.55e-3)] {
        let want: Vec<(f64, f64)> = cases
            .iter()
            .map(|&(_, n)| (n as f64, 1.2 * per_particle * n as f64))
            .collect();
        let got = &chart.lines[k].points;
        assert_eq!(got.len(), 3);
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g.0, w.0);
            assert!((g.1 - w.1).abs() < 1e-9 * w.1, "{g:?} against {w:?}");
        }
    }
    // The reference: through the smallest case of the last thread count, slope 1.
    let r = &chart.lines[0].points;
    assert_eq!(r[0], chart.lines[2].points[0]);
    assert!((r[1].1 / r[0].1 - r[1].0 / r[0].0).abs() < 1e-12);
    // Both axes cover the data; every data point is drawn in its line's colour.
    let axes = chart.axes();
    assert!(axes.x.log && axes.y.log);
    assert!(axes.x.lo <= 30_000.0 && axes.x.hi >= 480_000.0);
    assert!(axes.y.lo <= 0.55e-3 * 1.2 * 30_000.0 && axes.y.hi >= 1.2 * 480.0);
    let canvas = chart.render();
    let rgb = canvas.rgb();
    for (k, line) in chart.lines.iter().enumerate().skip(1) {
        for &(x, y) in &line.points {
            let (px, py) = axes.pixel(x, y);
            let at = 3 * (py as usize * canvas.width() + px as usize);
            assert_eq!(
                Rgb(rgb[at], rgb[at + 1], rgb[at + 2]),
                PALETTE[k - 1],
                "line {k} at N = {x}"
            );
        }
    }
    // A row without runs (a sweep stopped early) is left out.
    rows[5].runs.clear();
    assert_eq!(sweep_chart(&rows).lines[2].points.len(), 2);
}
