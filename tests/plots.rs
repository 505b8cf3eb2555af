//! Plots of a run: a synthetic output directory (series.csv, summary.json, case.toml and VTU
//! frames written here), `plot_run`, the comparison, and a small decoder for the PNG files the
//! crate writes (stored deflate blocks only), so that pixels can be checked against the data.

use mps::math::Vector;
use mps::output::FrameIndex;
use mps::particles::{Kind, NO_BODY, Particles};
use mps::plot::{self, CompareOptions, Figure, PALETTE, PlotOptions, Rgb};
use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

// ------------------------------------------------------------------------------------------
// A minimal PNG decoder for 8-bit RGB images in stored deflate blocks, checking every CRC,
// the zlib header and the Adler-32.
// ------------------------------------------------------------------------------------------

/// A decoded image: width, height, RGB rows from the top, and the total IDAT length.
struct Image {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
    idat_len: usize,
}

impl Image {
    fn pixel(&self, x: i64, y: i64) -> Rgb {
        let k = 3 * (y as usize * self.width + x as usize);
        Rgb(self.rgb[k], self.rgb[k + 1], self.rgb[k + 2])
    }
}

/// Bit-by-bit CRC-32, independent of the crate's table-driven one.
fn crc32_slow(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 == 1 {
                (c >> 1) ^ 0xEDB8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

fn adler32_slow(bytes: &[u8]) -> u32 {
    let (mut a, mut b) = (1u64, 0u64);
    for &x in bytes {
        a = (a + x as u64) % 65521;
        b = (b + a) % 65521;
    }
    ((b << 16) | a) as u32
}

fn be32(b: &[u8]) -> u32 {
    u32::from_be_bytes([b[0], b[1], b[2], b[3]])
}

fn decode_png(bytes: &[u8]) -> Image {
    assert_eq!(
        &bytes[..8],
        &[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]
    );
    let (mut pos, mut width, mut height) = (8, 0, 0);
    let mut idat = Vec::new();
    let mut chunks = Vec::new();
    while pos < bytes.len() {
        let len = be32(&bytes[pos..]) as usize;
        let kind = &bytes[pos + 4..pos + 8];
        let data = &bytes[pos + 8..pos + 8 + len];
        let crc = be32(&bytes[pos + 8 + len..]);
        assert_eq!(crc, crc32_slow(&bytes[pos + 4..pos + 8 + len]), "chunk CRC");
        chunks.push(String::from_utf8_lossy(kind).into_owned());
        match kind {
            b"IHDR" => {
                width = be32(data) as usize;
                height = be32(&data[4..]) as usize;
                assert_eq!(&data[8..13], &[8, 2, 0, 0, 0], "8-bit RGB, no interlace");
            }
            b"IDAT" => idat.extend_from_slice(data),
            _ => {}
        }
        pos += 12 + len;
    }
    assert_eq!(chunks.first().map(String::as_str), Some("IHDR"));
    assert_eq!(chunks.last().map(String::as_str), Some("IEND"));
    assert_eq!(pos, bytes.len());
    // zlib: header, stored blocks, Adler-32.
    assert_eq!((idat[0] as u32 * 256 + idat[1] as u32) % 31, 0);
    assert_eq!(idat[0] & 0x0f, 8, "deflate");
    let mut raw = Vec::new();
    let mut p = 2;
    loop {
        let header = idat[p];
        assert_eq!(header & 0b110, 0, "stored block");
        let len = u16::from_le_bytes([idat[p + 1], idat[p + 2]]);
        let nlen = u16::from_le_bytes([idat[p + 3], idat[p + 4]]);
        assert_eq!(len, !nlen);
        raw.extend_from_slice(&idat[p + 5..p + 5 + len as usize]);
        p += 5 + len as usize;
        if header & 1 == 1 {
            break;
        }
    }
    assert_eq!(be32(&idat[p..]), adler32_slow(&raw));
    assert_eq!(p + 4, idat.len());
    // Unfilter (the crate writes filter type 0 only).
    let row = 3 * width;
    assert_eq!(raw.len(), height * (row + 1));
    let mut rgb = Vec::with_capacity(height * row);
    for y in 0..height {
        assert_eq!(raw[y * (row + 1)], 0, "filter type");
        rgb.extend_from_slice(&raw[y * (row + 1) + 1..(y + 1) * (row + 1)]);
    }
    Image {
        width,
        height,
        rgb,
        idat_len: idat.len(),
    }
}

fn read_png(path: &Path) -> Image {
    decode_png(&fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
}

// ------------------------------------------------------------------------------------------
// A synthetic run
// ------------------------------------------------------------------------------------------

const T_ENTRY: f64 = 0.0102;
const DT: f64 = 0.0005;
const STEPS: usize = 100;
const L0: f64 = 0.01;
const KEEL: (f64, f64) = (1.0, 0.98);

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mps-plots-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

/// Downward velocity of the synthetic body: slows by `decel` m/s² after entry.
fn velocity(t: f64, decel: f64) -> f64 {
    3.0 + 9.8 * t.min(T_ENTRY) - decel * (t - T_ENTRY).max(0.0)
}

/// Vertical force: `k` · (t − t_entry) after entry.
fn force(t: f64, k: f64) -> f64 {
    k * (t - T_ENTRY).max(0.0)
}

fn sensor(t: f64) -> f64 {
    2.0e6 * (t - T_ENTRY).max(0.0)
}

fn body_columns() -> Vec<&'static str> {
    vec![
        "body_x",
        "body_y",
        "body_rotation",
        "body_vx",
        "body_vy",
        "body_omega",
        "force_x",
        "force_y",
        "moment",
        "keel_y",
        "p_S1",
        "p_R1",
    ]
}

/// Writes series.csv: the base columns, and for a body the body columns with `decel` and `k`.
fn write_series(dir: &Path, body: Option<(f64, f64)>) {
    let mut cols = vec![
        "t",
        "dt",
        "n_fluid",
        "ppe_iterations",
        "ppe_residual",
        "max_speed",
        "kinetic_energy",
        "n_surface",
        "n_escaped",
    ];
    if body.is_some() {
        cols.extend(body_columns());
    }
    let mut s = cols.join(",") + "\n";
    for k in 1..=STEPS {
        let t = k as f64 * DT;
        let mut row = vec![
            t,
            DT,
            3000.0,
            (10 + k % 3) as f64,
            1e-9,
            0.5 + t,
            100.0 * t * t,
            80.0,
            0.0,
        ];
        if let Some((decel, kf)) = body {
            let v = velocity(t, decel);
            row.extend([
                KEEL.0,
                1.2,
                0.0,
                0.0,
                -v,
                0.0,
                0.0,
                force(t, kf),
                0.0,
                KEEL.1,
                sensor(t),
                0.5 * sensor(t),
            ]);
        }
        let r: Vec<String> = row.iter().map(|v| v.to_string()).collect();
        s += &(r.join(",") + "\n");
    }
    // A half-written last row, as a killed run leaves: skipped by the reader.
    s += "0.0505,0.0005,30";
    fs::write(dir.join("series.csv"), s).unwrap();
}

/// A block of still water with hydrostatic pressure, its top row flagged as free surface,
/// and (with a body) a V of wall particles with a dummy layer inside, keel at `KEEL`.
fn particles(body: bool) -> Particles {
    let mut p = Particles::default();
    let on_wedge = |x: f64, y: f64| body && y > KEEL.1 + (x - KEEL.0).abs() * 0.577 - 0.5 * L0;
    for i in 0..80 {
        for j in 0..40 {
            let (x, y) = (0.6 + (i as f64 + 0.5) * L0, 0.6 + (j as f64 + 0.5) * L0);
            if on_wedge(x, y) {
                continue;
            }
            p.push(Vector::new(x, y), Kind::Fluid, NO_BODY);
            let k = p.len() - 1;
            p.p[k] = 1000.0 * 9.8 * (1.0 - y);
            p.surface[k] = j == 39;
        }
    }
    if body {
        for s in 0..=30 {
            let d = s as f64 * L0 * 0.866;
            for side in [-1.0, 1.0] {
                let (x, y) = (KEEL.0 + side * d, KEEL.1 + d * 0.577);
                p.push(Vector::new(x, y), Kind::Wall, 0);
                p.push(Vector::new(x, y + L0), Kind::Dummy, 0);
            }
        }
    }
    p
}

/// Writes summary.json, case.toml and frames at 0, 5, 10, 15 and 20 ms after entry (to the
/// nearest 0.1 ms).
fn write_run(dir: &Path, case: &str, body: Option<(f64, f64)>) {
    write_series(dir, body);
    let entry = if body.is_some() {
        format!(",\n  \"t_entry\": {T_ENTRY},\n  \"v_entry\": 3.1")
    } else {
        String::new()
    };
    fs::write(
        dir.join("summary.json"),
        format!("{{\n  \"case\": \"{case}\"{entry}\n}}\n"),
    )
    .unwrap();
    fs::write(
        dir.join("case.toml"),
        format!("name = \"{case}\"\n[particles]\nl0 = {L0}\n"),
    )
    .unwrap();
    let mut frames = FrameIndex::new(&dir.join("frames")).unwrap();
    let p = particles(body.is_some());
    let times: &[f64] = if body.is_some() {
        &[0.0, 0.015, 0.020, 0.025, 0.030]
    } else {
        &[0.0, 0.05]
    };
    for &t in times {
        frames.write(t, &p).unwrap();
    }
}

fn names(paths: &[PathBuf]) -> BTreeSet<String> {
    paths
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect()
}

fn figure<'a>(figs: &'a [(String, Figure)], name: &str) -> &'a Figure {
    &figs.iter().find(|(n, _)| n == name).unwrap().1
}

// ------------------------------------------------------------------------------------------
// Tests
// ------------------------------------------------------------------------------------------

#[test]
fn png_encoder_round_trips_across_blocks() {
    for (w, h) in [(3, 2), (200, 150)] {
        let rgb: Vec<u8> = (0..w * h * 3).map(|k| (k * 7 % 251) as u8).collect();
        let img = decode_png(&plot::encode_png(w, h, &rgb));
        assert_eq!((img.width, img.height), (w, h));
        assert_eq!(img.rgb, rgb);
        let raw = h * (3 * w + 1);
        let blocks = raw.div_ceil(plot::MAX_STORED_BLOCK);
        assert_eq!(img.idat_len, 2 + 5 * blocks + raw + 4);
    }
}

#[test]
fn wedge_run_writes_every_plot_and_the_pixels_follow_the_series() {
    let dir = temp_dir("wedge");
    write_run(&dir, "synthetic-wedge", Some((20.0, 1.0e5)));
    let files = plot::plot_run(&dir).unwrap();
    let expected: BTreeSet<String> = [
        "velocity.png",
        "velocity_entry.png",
        "pressure_S1.png",
        "pressure_R1.png",
        "force_y.png",
        "ppe_iterations.png",
        "snapshot_05ms.png",
        "snapshot_10ms.png",
        "snapshot_15ms.png",
        "snapshot_20ms.png",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    assert_eq!(names(&files), expected);
    let figs = plot::run_figures(&dir, &PlotOptions::default()).unwrap();
    assert_eq!(figs.len(), files.len());
    for f in &files {
        assert!(f.starts_with(dir.join("plots")));
        let img = read_png(f);
        let name = f.file_name().unwrap().to_string_lossy();
        let fig = figure(&figs, &name);
        assert_eq!((img.width, img.height), fig.size(), "{name}");
        assert_eq!(img.rgb, fig.render().rgb(), "{name} is the figure drawn");
    }

    // The enlarged velocity window: every point after entry lands on a pixel of the line's
    // colour, where the data says.
    let img = read_png(&dir.join("plots/velocity_entry.png"));
    let Figure::Chart(chart) = figure(&figs, "velocity_entry.png") else {
        panic!("velocity_entry.png is a chart")
    };
    let axes = chart.axes();
    assert_eq!((axes.x.lo, axes.x.hi), (0.0, 0.035));
    let mut checked = 0;
    for k in 1..=STEPS {
        let t = k as f64 * DT;
        if t - T_ENTRY < 0.002 || t - T_ENTRY > 0.033 {
            continue;
        }
        let (px, py) = axes.pixel(t - T_ENTRY, velocity(t, 20.0));
        assert_eq!(img.pixel(px, py), PALETTE[0], "t = {t}");
        checked += 1;
    }
    assert!(checked > 50);
    // Far from the line, the background.
    let (px, py) = axes.pixel(
        0.03,
        velocity(T_ENTRY + 0.03, 20.0) + 0.5 * (axes.y.hi - axes.y.lo),
    );
    assert!(axes.area.contains(px, py));
    assert_ne!(img.pixel(px, py), PALETTE[0]);
    let in_window = (1..=STEPS)
        .map(|k| k as f64 * DT - T_ENTRY)
        .filter(|x| (0.0..=0.035).contains(x))
        .count();
    assert_eq!(
        chart.pixels_of(0).len(),
        in_window,
        "points inside the window"
    );

    // The force after entry: starts at 0 s after entry, values as written.
    let Figure::Chart(force_chart) = figure(&figs, "force_y.png") else {
        panic!()
    };
    let img = read_png(&dir.join("plots/force_y.png"));
    let fa = force_chart.axes();
    assert_eq!(fa.x.lo, 0.0);
    for t in [0.02, 0.03, 0.04] {
        let (px, py) = fa.pixel(t - T_ENTRY, force(t, 1.0e5));
        assert_eq!(img.pixel(px, py), PALETTE[0]);
    }
    assert!(force_chart.y_label.contains("N/m") && force_chart.x_label.contains("t_entry"));
    // Pressure in kPa.
    let Figure::Chart(p_chart) = figure(&figs, "pressure_S1.png") else {
        panic!()
    };
    let top = p_chart.lines[0].points.last().unwrap();
    assert!((top.1 - sensor(STEPS as f64 * DT) * 1e-3).abs() < 1e-9);
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn snapshots_show_pressure_surface_and_body() {
    let dir = temp_dir("snap");
    write_run(&dir, "synthetic-wedge", Some((20.0, 1.0e5)));
    let figs = plot::run_figures(&dir, &PlotOptions::default()).unwrap();
    let Figure::Snapshot(s) = figure(&figs, "snapshot_10ms.png") else {
        panic!("snapshot_10ms.png is a snapshot")
    };
    // The frame nearest entry + 10 ms is the one at 0.020 s.
    assert!(s.title.contains("9.8 ms"), "{}", s.title);
    // Cropped around the keel: −0.35..0.35 m, −0.25..0.15 m.
    assert!((s.region.x0 - (KEEL.0 - 0.35)).abs() < 1e-12);
    assert!((s.region.y1 - (KEEL.1 + 0.15)).abs() < 1e-12);
    assert!((s.radius - 0.5 * L0).abs() < 1e-12);
    let canvas = s.render();
    let axes = s.axes();
    let at = |x: f64, y: f64| {
        let (px, py) = axes.pixel(x, y);
        canvas.get(px, py).unwrap()
    };
    // Body wall particle, surface particle, interior fluid particle.
    assert_eq!(at(KEEL.0 + 0.1 * 0.866, KEEL.1 + 0.1 * 0.5), plot::GREY);
    assert_eq!(at(0.705, 0.995), plot::BLACK);
    let (lo, hi) = s.pressure;
    assert!(lo <= 0.0 && hi >= 1000.0 * 9.8 * 0.265);
    let (x, y) = (0.705, 0.805);
    assert_eq!(
        at(x, y),
        plot::colormap((9800.0 * (1.0 - y) - lo) / (hi - lo))
    );
    // The same colour scale on every snapshot of the run.
    for (n, f) in &figs {
        if let Figure::Snapshot(o) = f {
            assert_eq!(o.pressure, s.pressure, "{n}");
        }
    }
    // Snapshot times are options; a time beyond the frames is skipped.
    let opts = PlotOptions {
        snapshot_times: vec![0.005, 0.5],
        ..Default::default()
    };
    let snaps = plot::run_snapshots(&plot::Run::load(&dir).unwrap(), &opts).unwrap();
    assert_eq!(snaps.len(), 1);
    assert_eq!(snaps[0].0, "snapshot_05ms.png");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn run_without_body_plots_speed_energy_iterations_and_the_last_frame() {
    let dir = temp_dir("nobody");
    write_run(&dir, "synthetic-tank", None);
    let files = plot::plot_run(&dir).unwrap();
    let expected: BTreeSet<String> = [
        "max_speed.png",
        "kinetic_energy.png",
        "ppe_iterations.png",
        "snapshot_final.png",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    assert_eq!(names(&files), expected);
    let img = read_png(&dir.join("plots/max_speed.png"));
    assert_eq!(
        (img.width, img.height),
        (plot::CHART_WIDTH, plot::CHART_HEIGHT)
    );
    let figs = plot::run_figures(&dir, &PlotOptions::default()).unwrap();
    let Figure::Snapshot(s) = figure(&figs, "snapshot_final.png") else {
        panic!()
    };
    assert!(s.title.contains("0.0500 s"), "{}", s.title);
    // The whole domain: every particle inside the region.
    assert!((0..s.cloud.len()).all(|i| s.region.contains(s.cloud.x[i], s.cloud.y[i])));
    let img = read_png(&dir.join("plots/snapshot_final.png"));
    assert_eq!((img.width, img.height), s.size());
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn plot_run_without_series_names_the_missing_file() {
    let dir = temp_dir("empty");
    let err = plot::plot_run(&dir).unwrap_err();
    assert!(err.contains("series.csv"), "{err}");
    let err = plot::plot_run(&dir.join("does-not-exist")).unwrap_err();
    assert!(err.contains("series.csv"), "{err}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn compare_overlays_runs_reference_and_theory() {
    let root = temp_dir("compare");
    let (a, b) = (root.join("a"), root.join("b"));
    for (d, case, k) in [(&a, "wedge-a", 1.0e5), (&b, "wedge-b", 0.5e5)] {
        fs::create_dir_all(d).unwrap();
        write_run(d, case, Some((10.0, k)));
    }
    let reference = root.join("zhao.csv");
    fs::write(
        &reference,
        "# digitised force\nt,F\n0,0\n# mid\n0.01,3000\n0.02,6000\n",
    )
    .unwrap();
    let out = root.join("sub/force.png");
    let opts = CompareOptions {
        out: out.clone(),
        column: Some("force_y".into()),
        reference: Some(reference),
        theory: true,
        window: None,
    };
    let dirs = vec![a.clone(), b.clone()];
    assert_eq!(plot::compare(&dirs, &opts).unwrap(), out);
    let img = read_png(&out);
    assert_eq!(
        (img.width, img.height),
        (plot::CHART_WIDTH, plot::CHART_HEIGHT)
    );
    let chart = plot::compare_chart(&dirs, &opts).unwrap();
    let labels: Vec<&str> = chart.lines.iter().map(|l| l.label.as_str()).collect();
    assert_eq!(labels[..3], ["wedge-a", "wedge-b", "zhao"]);
    assert!(labels[3].starts_with("Wagner") && labels[4].starts_with("generalized Wagner"));
    assert_eq!(
        chart.lines[2].points,
        vec![(0.0, 0.0), (0.01, 3000.0), (0.02, 6000.0)]
    );
    // Wagner: F = C rho V^3 t.
    let (t, f) = *chart.lines[3].points.last().unwrap();
    assert!((f - 23.25 * 1000.0 * 3.13f64.powi(3) * t).abs() < 1e-6 * f);
    assert!(chart.x_label.contains("t_entry") && chart.y_label.contains("N/m"));
    let axes = chart.axes();
    for (k, kf) in [(0, 1.0e5), (1, 0.5e5)] {
        for t in [0.025, 0.035, 0.045] {
            let (px, py) = axes.pixel(t - T_ENTRY, force(t, kf));
            assert_eq!(img.pixel(px, py), PALETTE[k], "run {k}, t = {t}");
        }
    }

    // Default column for body runs: the downward velocity, after entry.
    let opts = CompareOptions {
        out: root.join("v.png"),
        ..Default::default()
    };
    let chart = plot::compare_chart(&dirs, &opts).unwrap();
    assert!(chart.y_label.starts_with("-body_vy"));
    let first = chart.lines[0].points[0];
    assert!(first.0 >= 0.0 && (first.1 - velocity(first.0 + T_ENTRY, 10.0)).abs() < 1e-9);
    plot::compare(&dirs, &opts).unwrap();
    assert_eq!(read_png(&root.join("v.png")).width, plot::CHART_WIDTH);

    // Errors: theory on another column, a missing column, a missing run.
    let bad = |o: CompareOptions, d: &[PathBuf]| plot::compare_chart(d, &o).unwrap_err();
    let e = bad(
        CompareOptions {
            theory: true,
            ..Default::default()
        },
        &dirs,
    );
    assert!(e.contains("force_y"), "{e}");
    let e = bad(
        CompareOptions {
            column: Some("nope".into()),
            ..Default::default()
        },
        &dirs,
    );
    assert!(e.contains("nope"), "{e}");
    let e = bad(CompareOptions::default(), &[root.join("missing")]);
    assert!(e.contains("series.csv"), "{e}");
    fs::remove_dir_all(&root).unwrap();
}

#[test]
fn tables_skip_comments_and_broken_rows() {
    let t = plot::Table::parse("# note\nt,v\n0,1\n# more\n1,2\n2,x\n3\n").unwrap();
    assert_eq!(t.columns, ["t", "v"]);
    assert_eq!(t.column("v").unwrap(), [1.0, 2.0]);
    let t = plot::Table::parse("0,5\n1,6\n").unwrap();
    assert_eq!(t.columns, ["column1", "column2"]);
    assert_eq!(t.rows(), 2);
}
