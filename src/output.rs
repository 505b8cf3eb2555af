//! Output files: the `series.csv` time series, VTU frames with a PVD index for ParaView, and
//! atomic writes (a temporary file renamed into place) so that no reader ever sees half a file.

use crate::math::Real;
use crate::particles::Particles;
use std::fmt::Write as _;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// Writes `bytes` to `path` atomically: into `path.tmp`, flushed, then renamed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// The per-step time series, one CSV row per step, flushed every few rows.
pub struct Series {
    out: BufWriter<File>,
    columns: usize,
    rows_since_flush: usize,
}

/// Rows between flushes of `series.csv`: a killed run loses at most this many.
const FLUSH_EVERY: usize = 20;

/// Buffer of `series.csv`, far larger than `FLUSH_EVERY` rows, so that the buffer never fills
/// between two flushes: every write to the file is a run of whole rows, and a killed process
/// leaves no half row behind.
const SERIES_BUFFER: usize = 1 << 20;

impl Series {
    /// Creates the file and writes the header.
    pub fn create(path: &Path, columns: &[String]) -> std::io::Result<Self> {
        let mut out = BufWriter::with_capacity(SERIES_BUFFER, File::create(path)?);
        writeln!(out, "{}", columns.join(","))?;
        out.flush()?;
        Ok(Series {
            out,
            columns: columns.len(),
            rows_since_flush: 0,
        })
    }

    /// Reopens an existing series for appending after its first `rows` data rows (rows written
    /// after a checkpoint are dropped). The kept part is rewritten atomically first.
    pub fn resume(path: &Path, columns: &[String], rows: u64) -> std::io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        let mut kept = String::with_capacity(text.len());
        let mut lines = text.lines();
        let header = lines.next().unwrap_or_default();
        if header != columns.join(",") {
            return Err(std::io::Error::other(
                "series.csv has other columns than the case",
            ));
        }
        kept.push_str(header);
        kept.push('\n');
        for _ in 0..rows {
            match lines.next() {
                Some(l) => {
                    kept.push_str(l);
                    kept.push('\n');
                }
                None => {
                    return Err(std::io::Error::other(
                        "series.csv has fewer rows than the checkpoint",
                    ));
                }
            }
        }
        write_atomic(path, kept.as_bytes())?;
        let f = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(Series {
            out: BufWriter::with_capacity(SERIES_BUFFER, f),
            columns: columns.len(),
            rows_since_flush: 0,
        })
    }

    /// Appends one row; values are written with full round-trip precision.
    pub fn row(&mut self, values: &[Real]) -> std::io::Result<()> {
        debug_assert_eq!(values.len(), self.columns);
        let mut line = String::with_capacity(values.len() * 12);
        for (k, v) in values.iter().enumerate() {
            if k > 0 {
                line.push(',');
            }
            write!(line, "{v}").unwrap();
        }
        writeln!(self.out, "{line}")?;
        self.rows_since_flush += 1;
        if self.rows_since_flush >= FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Flushes buffered rows to disk.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.rows_since_flush = 0;
        self.out.flush()
    }
}

/// Renders the particles as a VTK UnstructuredGrid (`.vtu`, ASCII) of vertex cells, with point
/// data `velocity`, `pressure`, `number_density`, `kind` (0 fluid, 1 wall, 2 dummy), `surface`
/// (0/1), `body` (−1 none) and `id`.
pub fn vtu(p: &Particles) -> String {
    let n = p.len();
    let mut s = String::with_capacity(n * 120 + 2048);
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
    writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">").unwrap();
    s.push_str("<PointData Scalars=\"pressure\" Vectors=\"velocity\">\n");
    s.push_str("<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for v in &p.vel {
        writeln!(s, "{:e} {:e} 0", v.x, v.y).unwrap();
    }
    s.push_str("</DataArray>\n<DataArray type=\"Float64\" Name=\"pressure\" format=\"ascii\">\n");
    for v in &p.p {
        writeln!(s, "{v:e}").unwrap();
    }
    s.push_str(
        "</DataArray>\n<DataArray type=\"Float64\" Name=\"number_density\" format=\"ascii\">\n",
    );
    for v in &p.n {
        writeln!(s, "{v:e}").unwrap();
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int32\" Name=\"kind\" format=\"ascii\">\n");
    for k in &p.kind {
        writeln!(s, "{}", *k as u8).unwrap();
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int32\" Name=\"surface\" format=\"ascii\">\n");
    for b in &p.surface {
        writeln!(s, "{}", *b as u8).unwrap();
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int32\" Name=\"body\" format=\"ascii\">\n");
    for b in &p.body {
        writeln!(
            s,
            "{}",
            if *b == crate::particles::NO_BODY {
                -1
            } else {
                *b as i64
            }
        )
        .unwrap();
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int32\" Name=\"id\" format=\"ascii\">\n");
    for b in &p.id {
        writeln!(s, "{b}").unwrap();
    }
    s.push_str("</DataArray>\n</PointData>\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for q in &p.pos {
        writeln!(s, "{:e} {:e} 0", q.x, q.y).unwrap();
    }
    s.push_str("</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">\n");
    for k in 0..n {
        writeln!(s, "{k}").unwrap();
    }
    s.push_str("</DataArray>\n<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 1..=n {
        writeln!(s, "{k}").unwrap();
    }
    s.push_str("</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..n {
        s.push_str("1\n");
    }
    s.push_str("</DataArray>\n</Cells>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
}

/// Reads back the named ASCII data array of a `.vtu` written by [`vtu`] (for tests and
/// post-processing): the numbers between its `<DataArray ... Name="name">` and `</DataArray>`.
/// `Points` is read with the name `Points`.
pub fn read_vtu_array(text: &str, name: &str) -> Option<Vec<f64>> {
    let start = if name == "Points" {
        let p = text.find("<Points>")?;
        p + text[p..].find('>')? + 1
    } else {
        text.find(&format!("Name=\"{name}\""))?
    };
    let body = start + text[start..].find('>')? + 1;
    let end = body + text[body..].find("</DataArray>")?;
    text[body..end]
        .split_whitespace()
        .map(|t| t.parse().ok())
        .collect()
}

/// The frame index of a run: file names and times, rewritten as `frames.pvd` after each frame.
#[derive(Default)]
pub struct FrameIndex {
    dir: PathBuf,
    entries: Vec<(Real, String)>,
}

impl FrameIndex {
    /// A new index for frames in `dir` (created if missing).
    pub fn new(dir: &Path) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        Ok(FrameIndex {
            dir: dir.to_path_buf(),
            entries: Vec::new(),
        })
    }

    /// Writes one frame at time `t` and updates the index.
    pub fn write(&mut self, t: Real, p: &Particles) -> std::io::Result<()> {
        let name = format!("frame_{:05}.vtu", self.entries.len());
        write_atomic(&self.dir.join(&name), vtu(p).as_bytes())?;
        self.entries.push((t, name));
        let mut pvd = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
        );
        for (t, f) in &self.entries {
            writeln!(pvd, "<DataSet timestep=\"{t}\" part=\"0\" file=\"{f}\"/>").unwrap();
        }
        pvd.push_str("</Collection>\n</VTKFile>\n");
        write_atomic(&self.dir.join("frames.pvd"), pvd.as_bytes())
    }

    /// An index continuing from frames already written (on resume).
    pub fn with_entries(dir: &Path, entries: Vec<(Real, String)>) -> std::io::Result<Self> {
        let mut f = FrameIndex::new(dir)?;
        f.entries = entries;
        Ok(f)
    }

    /// The frames written: (time, file name).
    pub fn entries(&self) -> &[(Real, String)] {
        &self.entries
    }

    /// Number of frames written.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no frame was written.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vector;
    use crate::particles::{Kind, NO_BODY};

    #[test]
    fn vtu_reads_back() {
        let mut p = Particles::default();
        p.push(Vector::new(0.25, -1.5e-3), Kind::Fluid, NO_BODY);
        p.push(Vector::new(1.0, 2.0), Kind::Dummy, 0);
        p.p[0] = 1234.5678;
        p.vel[1] = Vector::new(-3.0, 0.125);
        let s = vtu(&p);
        assert_eq!(
            read_vtu_array(&s, "pressure").unwrap(),
            vec![1234.5678, 0.0]
        );
        assert_eq!(read_vtu_array(&s, "kind").unwrap(), vec![0.0, 2.0]);
        assert_eq!(read_vtu_array(&s, "body").unwrap(), vec![-1.0, 0.0]);
        assert_eq!(
            read_vtu_array(&s, "velocity").unwrap(),
            vec![0.0, 0.0, 0.0, -3.0, 0.125, 0.0]
        );
        assert_eq!(
            read_vtu_array(&s, "Points").unwrap(),
            vec![0.25, -1.5e-3, 0.0, 1.0, 2.0, 0.0]
        );
    }
}
