//! The pressure map of a body (`output.pressure_map`): over a window of times after entry, the
//! pressure on the first body's outline at every step, written to `pressure_map.csv`.
//!
//! Each row is one wall element of the body at one step: the solver's own pressure on the
//! outline (see `body::fluid`), as the force and the sensors integrate it, with the element's
//! place on the outline. `s` is the arc length along the outline from the keel (the outline's
//! lowest point in the body frame), positive counter-clockwise, so on the right side of an
//! upright section, and negative on the left; x and y are in the body's frame from the keel, as
//! in `profiles.csv`. A panel's load history, or where along the body a load's step-to-step
//! changes come from, is read from it without writing a frame at every step.

use super::Simulation;
use crate::body::RigidBody;
use crate::math::Real;
use serde::{Deserialize, Serialize};

/// The pressure on a body's outline at one step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapStep {
    /// Time after entry at the end of the step (s).
    pub time_after_entry: Real,
    /// Per wall element of the body, in outline order: its pressure on the outline (Pa).
    pub p: Vec<Real>,
}

/// Per wall element of `body`, in outline order: its arc length s from the keel along the
/// outline, positive counter-clockwise, and its place (x, y) in the body frame from the keel
/// (m).
pub fn element_places(body: &RigidBody) -> Vec<[Real; 3]> {
    let pts: Vec<_> = body.elements.iter().map(|e| e.surface).collect();
    let n = pts.len();
    if n == 0 {
        return Vec::new();
    }
    let keel = (0..n)
        .min_by(|&a, &b| {
            let (da, db) = ((pts[a] - body.keel).norm2(), (pts[b] - body.keel).norm2());
            da.total_cmp(&db)
        })
        .expect("a body has wall elements");
    let perimeter: Real = (0..n).map(|k| (pts[(k + 1) % n] - pts[k]).norm()).sum();
    let mut s = vec![0.0; n];
    let mut run = 0.0;
    for step in 1..n {
        let (a, b) = ((keel + step - 1) % n, (keel + step) % n);
        run += (pts[b] - pts[a]).norm();
        s[b] = if run <= 0.5 * perimeter {
            run
        } else {
            run - perimeter
        };
    }
    (0..n)
        .map(|k| {
            let q = pts[k] - body.keel;
            [s[k], q.x, q.y]
        })
        .collect()
}

impl Simulation {
    /// Records the outline pressure of the step that ended at the current time when it lies in
    /// the `output.pressure_map` window after entry.
    pub(super) fn record_pressure_map(&mut self) {
        let (Some([a, b]), Some(te)) = (self.case.output.pressure_map, self.records.t_entry) else {
            return;
        };
        let tau = self.t - te;
        if tau < a || tau > b {
            return;
        }
        self.records.pressure_map.push(MapStep {
            time_after_entry: tau,
            p: self.bodies.list[0].wall_pressure.clone(),
        });
    }
}

/// `pressure_map.csv`: a header, then one row per step and wall element, the steps in time
/// order and the elements in outline order: `time_after_entry,s,x,y,p`.
pub fn csv(places: &[[Real; 3]], steps: &[MapStep]) -> String {
    let mut out = String::from("time_after_entry,s,x,y,p\n");
    for st in steps {
        for (&[s, x, y], p) in places.iter().zip(&st.p) {
            out.push_str(&format!("{},{s},{x},{y},{p}\n", st.time_after_entry));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::case::{Case, Overrides};

    /// The constant-velocity wedge at a coarse spacing, run to `end` with a pressure map over
    /// 0–`window` s after entry.
    fn wedge(end: Real, window: Real) -> Simulation {
        let mut c = Case::load("wedge-constant-velocity").unwrap();
        c.apply(&Overrides {
            l0: Some(0.02),
            dt: None,
            end_time: Some(end),
        })
        .unwrap();
        c.output.frames = false;
        c.output.pressure_map = Some([0.0, window]);
        Simulation::new(c)
    }

    #[test]
    fn arc_length_runs_from_the_keel_counter_clockwise_to_the_right() {
        let sim = wedge(0.05, 0.01);
        let b = &sim.bodies.list[0];
        let places = element_places(b);
        assert_eq!(places.len(), b.elements.len());
        let keel = places.iter().position(|q| q[0] == 0.0).unwrap();
        assert!(places[keel][1].abs() < 1e-12 && places[keel][2].abs() < 1e-12);
        // Along the right side s grows with x, along the left side it falls (negative) as x
        // does, and on the sides s is the distance from the keel along them.
        let beta = sim.case.body[0].deadrise.unwrap().to_radians();
        for &[s, x, y] in &places {
            if y > 1e-9 && y < 0.1 {
                assert_eq!(s.signum(), x.signum(), "s {s} at x {x}");
                assert!((s.abs() - x.hypot(y)).abs() < 1e-9, "s {s} at ({x}, {y})");
                assert!((y / x.abs() - beta.tan()).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn the_map_holds_every_step_of_its_window_and_the_force_it_integrates() {
        let mut sim = wedge(0.05, 0.004);
        let mut steps_in_window = 0;
        while sim.records.t_entry.is_none_or(|te| sim.t - te <= 0.006) {
            sim.step().unwrap();
            if let Some(te) = sim.records.t_entry
                && sim.t - te <= 0.004
            {
                steps_in_window += 1;
                // The map's last row is this step's outline pressure: integrated over the
                // elements it gives the body's force.
                let last = sim.records.pressure_map.last().unwrap();
                let b = &sim.bodies.list[0];
                let fy: Real = b
                    .elements
                    .iter()
                    .zip(&last.p)
                    .map(|(e, p)| -p * e.ds * e.normal.rotated(b.theta).y)
                    .sum();
                assert!((fy - b.force.y).abs() <= 1e-9 * b.force.y.abs().max(1.0));
            }
        }
        assert!(steps_in_window > 3);
        assert_eq!(sim.records.pressure_map.len(), steps_in_window);
        let places = element_places(&sim.bodies.list[0]);
        let text = csv(&places, &sim.records.pressure_map);
        assert_eq!(
            text.lines().count(),
            1 + steps_in_window * sim.bodies.list[0].elements.len()
        );
        assert!(
            sim.records
                .pressure_map
                .iter()
                .any(|m| m.p.iter().any(|&p| p > 0.0))
        );
    }
}
