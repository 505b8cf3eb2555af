//! Pressure profiles along a body: at chosen times after entry (`output.profiles`), the pressure
//! on the outline at each of the body's wall elements with its place there, written to
//! `profiles.csv`, and the peak of each profile in `summary.json`.
//!
//! A profile is the solver's own pressure on the outline (see `body::fluid`) at the first step
//! that ends at or after its time, not interpolated in time. Positions are in the body's frame measured from the keel: x across the
//! body, y up along its axis, so a tilted or rolling wedge reads as an upright one.

use super::Simulation;
use crate::math::Real;
use crate::particles::Kind;
use crate::post::theory::Wedge;
use serde::{Deserialize, Serialize};

/// The pressure along a body at one time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Profile {
    /// Time after entry of the step it was taken at (s).
    pub time_after_entry: Real,
    /// Per wall particle of the body, in particle order: (x, y, p) with x, y in the body's
    /// frame from the keel (m) and p its pressure (Pa).
    pub points: Vec<[Real; 3]>,
}

/// The peak of one profile, with generalized Wagner's where it applies.
#[derive(Clone, Debug, Serialize)]
pub struct ProfilePeak {
    /// Time after entry (s).
    pub time_after_entry: Real,
    /// Largest pressure on the body (Pa).
    pub peak_pressure: Real,
    /// |x| of that pressure from the keel (m).
    pub peak_x: Real,
    /// The wetted half-width: the largest |x| under positive pressure on either side (m).
    pub wetted_half_width: Real,
    /// Generalized Wagner's peak pressure (Pa), for a wedge at prescribed constant velocity.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theory_peak_pressure: Option<Real>,
    /// Where it lies, |x| from the keel (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theory_peak_x: Option<Real>,
    /// Wagner's wetted half-width c = kVt (m).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub theory_half_width: Option<Real>,
}

impl Profile {
    /// The peak pressure, its |x| and the wetted half-width (zeros when nothing is wet).
    pub fn peak(&self) -> (Real, Real, Real) {
        let (mut p_max, mut x_max, mut wet) = (0.0, 0.0, 0.0);
        for &[x, _, p] in &self.points {
            if p > p_max {
                (p_max, x_max) = (p, x.abs());
            }
            if p > 0.0 {
                wet = Real::max(wet, x.abs());
            }
        }
        (p_max, x_max, wet)
    }
}

impl Simulation {
    /// Takes the profiles whose times after entry the step that ended at the current time has
    /// reached, in order.
    pub(super) fn record_profiles(&mut self) {
        let Some(te) = self.records.t_entry else {
            return;
        };
        let times = &self.case.output.profiles;
        while let Some(&tau) = times.get(self.records.profiles.len()) {
            if self.t - te < tau {
                break;
            }
            let b = &self.bodies.list[0];
            let p = &self.particles;
            let points = (0..p.len())
                .filter(|&i| p.body[i] == 0 && p.kind[i] == Kind::Wall)
                .map(|i| {
                    let e = b.element_of(p.id[i]);
                    let q = b.elements[e].surface - b.keel;
                    [q.x, q.y, b.wall_pressure[e]]
                })
                .collect();
            self.records.profiles.push(Profile {
                time_after_entry: self.t - te,
                points,
            });
        }
    }

    /// The peaks of the profiles taken, with generalized Wagner's for a wedge whose motion is a
    /// prescribed constant velocity (the theory's case).
    pub fn profile_peaks(&self) -> Vec<ProfilePeak> {
        let theory = Wedge::at_constant_velocity(&self.case);
        self.records
            .profiles
            .iter()
            .map(|pr| {
                let (peak_pressure, peak_x, wetted_half_width) = pr.peak();
                let t = pr.time_after_entry;
                let th = theory.as_ref().map(|w| {
                    let (p, u) = w.generalized_wagner_peak();
                    let c = w.wagner_half_width(w.velocity * t);
                    (p, u * c, c)
                });
                ProfilePeak {
                    time_after_entry: t,
                    peak_pressure,
                    peak_x,
                    wetted_half_width,
                    theory_peak_pressure: th.map(|x| x.0),
                    theory_peak_x: th.map(|x| x.1),
                    theory_half_width: th.map(|x| x.2),
                }
            })
            .collect()
    }
}

/// `profiles.csv`: a header, then one row per wall particle and profile:
/// `time_after_entry,x,y,p`.
pub fn csv(profiles: &[Profile]) -> String {
    let mut s = String::from("time_after_entry,x,y,p\n");
    for pr in profiles {
        for &[x, y, p] in &pr.points {
            s.push_str(&format!("{},{x},{y},{p}\n", pr.time_after_entry));
        }
    }
    s
}
