//! Reading a case: TOML text or a preset to a checked [`Case`], command-line overrides, and
//! the case back as TOML.

use super::options::TimeStep;
use super::presets::PRESETS;
use super::schema::Case;
use crate::math::Real;
use std::path::Path;

/// Overrides from the command line, applied before checking.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Replaces `particles.l0`.
    pub l0: Option<Real>,
    /// Replaces `time.dt`.
    pub dt: Option<Real>,
    /// Replaces `time.end`.
    pub end_time: Option<Real>,
}

/// The dotted name (`table.key`, `table[k].key` in the k-th entry of an array of tables) of
/// the key assigned on the line containing byte `at`, from the nearest table header above it;
/// used to name the key in parse errors.
fn key_at(text: &str, at: usize) -> Option<String> {
    let start = text[..at].rfind('\n').map_or(0, |k| k + 1);
    let line = text[start..].lines().next()?.trim();
    let key = line.split('=').next()?.trim();
    if !line.contains('=') || key.is_empty() {
        return None;
    }
    let above = || text[..start].lines().rev().map(str::trim);
    let name = |header: &str| {
        header
            .trim_matches(|c| c == '[' || c == ']')
            .trim()
            .to_string()
    };
    let table = match above().find(|l| l.starts_with('[')) {
        Some(h) if h.starts_with("[[") => {
            let t = name(h);
            // The entry's index: the headers of the same array up to this one.
            let k = above()
                .filter(|l| l.starts_with("[[") && name(l) == t)
                .count();
            format!("{t}[{}]", k - 1)
        }
        Some(h) => name(h),
        None => String::new(),
    };
    Some(if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    })
}

/// Collapses a parser message to one line.
fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// The corners of a `vertices_file`: `x, y` per line (commas or blanks between), `#` to the end
/// of a line a comment, blank lines skipped. The error names the file and the line.
fn read_vertices(path: &Path) -> Result<Vec<[Real; 2]>, String> {
    let what = format!("body.vertices_file {}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| format!("{what}: cannot read it: {e}"))?;
    let mut out = Vec::new();
    for (k, line) in text.trim_start_matches('\u{feff}').lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let v: Vec<&str> = line
            .split(|c: char| c == ',' || c.is_whitespace())
            .filter(|t| !t.is_empty())
            .collect();
        let xy: Option<Vec<Real>> = v.iter().map(|t| t.parse::<Real>().ok()).collect();
        match xy {
            Some(xy) if xy.len() == 2 => out.push([xy[0], xy[1]]),
            _ => {
                return Err(format!(
                    "{what} line {}: expected two numbers x, y (got '{line}')",
                    k + 1
                ));
            }
        }
    }
    Ok(out)
}

impl Case {
    /// Parses and checks a case from TOML text; a `vertices_file` is read relative to the
    /// current directory.
    pub fn from_toml(text: &str) -> Result<Case, String> {
        Case::from_toml_in(text, Path::new("."))
    }

    /// Parses and checks a case from TOML text, reading the files it names relative to `dir`:
    /// a `body.vertices_file` becomes the case's `body.vertices`, so that the case written to an
    /// output directory holds its outline.
    pub fn from_toml_in(text: &str, dir: &Path) -> Result<Case, String> {
        let mut case: Case = toml::from_str(text).map_err(|e| {
            let msg = one_line(e.message());
            match e.span() {
                Some(span) => {
                    let at = span.start.min(text.len());
                    let line = text[..at].matches('\n').count() + 1;
                    match key_at(text, at) {
                        Some(key) => format!("case file line {line}, key {key}: {msg}"),
                        None => format!("case file line {line}: {msg}"),
                    }
                }
                None => format!("case file: {msg}"),
            }
        })?;
        if let Some(b) = case.body.first_mut()
            && let Some(file) = b.vertices_file.take()
        {
            if b.shape != super::options::Shape::Polygon {
                return Err("body.vertices_file needs shape = \"polygon\"".into());
            }
            if !b.vertices.is_empty() {
                return Err("body.vertices and body.vertices_file: give one of them".into());
            }
            b.vertices = read_vertices(&dir.join(file))?;
        }
        case.check()?;
        Ok(case)
    }

    /// Loads a case from a preset name or a path to a TOML file.
    pub fn load(name_or_path: &str) -> Result<Case, String> {
        if let Some(p) = PRESETS.iter().find(|p| p.name == name_or_path) {
            return Case::from_toml(p.toml);
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            let names: Vec<_> = PRESETS.iter().map(|p| p.name).collect();
            return Err(format!(
                "no case file or preset named '{name_or_path}' (presets: {})",
                names.join(", ")
            ));
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read case file {}: {e}", path.display()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Case::from_toml_in(&text, dir).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// Applies command-line overrides and checks the result again, the memory estimate
    /// included.
    pub fn apply(&mut self, o: &Overrides) -> Result<(), String> {
        if let Some(v) = o.l0 {
            // The longest step that keeps still water stable is proportional to l0 (measured,
            // see `TimeSpec::dt_max_air`): the air step keeps its fraction of it.
            if let Some(air) = self.time.dt_max_air.as_mut()
                && self.particles.l0 > 0.0
            {
                *air *= v / self.particles.l0;
            }
            self.particles.l0 = v;
        }
        if let Some(v) = o.dt {
            self.time.dt = TimeStep::Fixed(v);
        }
        if let Some(v) = o.end_time {
            self.time.end = v;
        }
        self.check()?;
        self.check_memory()
    }

    /// The case as TOML (what `case.toml` in an output directory holds).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a case always serialises")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::case::{Dof, GradientForm, Side, Solver, Start};

    /// stored in an output directory or a checkpoint reads back the same.
    #[test]
    fn options_round_trip_with_their_spellings() {
        let mut c = Case::load("wedge-tilt0").unwrap();
        let spellings = [
            (Solver::CgAmg, "cg-amg"),
            (Solver::CgJacobi, "cg-jacobi"),
            (Solver::BicgstabJacobi, "bicgstab-jacobi"),
            (Solver::BicgstabAmg, "bicgstab-amg"),
        ];
        for (solver, word) in spellings {
            c.pressure.solver = solver;
            let text = c.to_toml();
            assert!(text.contains(&format!("solver = \"{word}\"")), "{text}");
            assert_eq!(Case::from_toml(&text).unwrap().pressure.solver, solver);
        }
        c.pressure.gradient = GradientForm::Conservative;
        let b = &mut c.body[0];
        b.start = Start::Contact;
        b.dofs = vec![Dof::X, Dof::Y, Dof::Rotation];
        b.sensor[0].side = Some(Side::Right);
        let text = c.to_toml();
        for line in [
            "gradient = \"conservative\"",
            "start = \"contact\"",
            "motion = \"free\"",
            "dofs = [\"x\", \"y\", \"rotation\"]",
            "shape = \"wedge\"",
            "side = \"right\"",
            "dt = \"auto\"",
        ] {
            assert!(text.contains(line), "no '{line}' in {text}");
        }
        assert_eq!(Case::from_toml(&text).unwrap().to_toml(), text);
    }

    #[test]
    fn refusals_name_the_key() {
        let base = PRESETS.iter().find(|p| p.name == "dambreak").unwrap().toml;
        let cases = [
            ("l0 = 0.002", "l0 = -0.01", "particles.l0"),
            ("gamma = 0.01", "gamma = 1.5", "pressure.gamma"),
            ("[pressure]", "[pressure]\nbogus = 1", "bogus"),
            ("dt = 0.0001", "dt = 0.0", "time.dt"),
            ("front = true", "front = 3", "output.front"),
            ("[pressure]", "[pressure]\nbogus = 1", "pressure.bogus"),
            ("solver = \"cg-amg\"", "solver = \"lu\"", "pressure.solver"),
            (
                "[pressure]",
                "[pressure]\ngradient = \"steep\"",
                "pressure.gradient",
            ),
            ("dt = 0.0001", "dt = \"often\"", "time.dt"),
        ];
        for (from, to, key) in cases {
            assert!(base.contains(from), "{from}");
            let text = base.replacen(from, to, 1);
            let err = Case::from_toml(&text).unwrap_err();
            assert!(err.contains(key), "{err}");
            assert!(!err.contains('\n'), "{err}");
        }
    }

    /// A parse error names the key with its table, and the entry of an array of tables.
    #[test]
    fn keys_are_named_with_their_table_and_entry() {
        let text = "a = 1\n[t]\nb = 2\n[[arr]]\nc = 3\n[[arr]]\nc = 4\n[[other]]\nd = 5\n";
        let at = |needle: &str| key_at(text, text.find(needle).unwrap());
        assert_eq!(at("a = 1").as_deref(), Some("a"));
        assert_eq!(at("b = 2").as_deref(), Some("t.b"));
        assert_eq!(at("c = 3").as_deref(), Some("arr[0].c"));
        assert_eq!(at("c = 4").as_deref(), Some("arr[1].c"));
        assert_eq!(at("d = 5").as_deref(), Some("other[0].d"));
        assert_eq!(at("[t]"), None);
    }
}
