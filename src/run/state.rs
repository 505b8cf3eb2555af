//! The state of a simulation: what a checkpoint keeps to resume a run at any step, so that it
//! continues to the bit as the uninterrupted one. Static data (tank, body shapes, operator
//! constants) are rebuilt from the case, which the state carries as its TOML.

use crate::body::RigidBody;
use crate::math::{Real, Vector};
use crate::particles::Particles;
use crate::step::StepperState;
use serde::{Deserialize, Serialize};

/// The format version of [`State`]. Formats 1 and 2 were the hand-coded checkpoints of
/// earlier versions.
pub const VERSION: u32 = 5;

/// Everything of a simulation that changes as it runs, with its case.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct State {
    /// The format version, [`VERSION`] when written by this version; first, so that a reader
    /// can check it before the rest.
    pub version: u32,
    /// The resolved case, as TOML.
    pub case: String,
    /// Simulated time (s).
    pub t: Real,
    /// All particles.
    pub particles: Particles,
    /// The motion of each body.
    pub bodies: Vec<BodyState>,
    /// The stepper's counters and what it carries from step to step.
    pub stepper: StepperState,
    /// Entry, sensor peaks and failure counts.
    pub records: Records,
}

/// The motion of a rigid body.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyState {
    /// Position of the centre of gravity (m).
    pub x: Vector,
    /// Rotation angle, counter-clockwise (rad).
    pub theta: Real,
    /// Velocity (m/s).
    pub v: Vector,
    /// Angular velocity (rad/s).
    pub omega: Real,
    /// Last hydrodynamic force per unit width (N/m).
    pub force: Vector,
    /// Last hydrodynamic moment about the centre of gravity (N·m/m).
    pub moment: Real,
}

impl BodyState {
    /// The motion of `b`.
    pub fn of(b: &RigidBody) -> Self {
        BodyState {
            x: b.x,
            theta: b.theta,
            v: b.v,
            omega: b.omega,
            force: b.force,
            moment: b.moment,
        }
    }

    /// Gives `b` this motion.
    pub fn apply(&self, b: &mut RigidBody) {
        (b.x, b.theta, b.v, b.omega) = (self.x, self.theta, self.v, self.omega);
        (b.force, b.moment) = (self.force, self.moment);
    }
}

/// What a run records as it goes: the body's entry, the sensors and the failure counts.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Records {
    /// Entry time: the keel crossing the calm surface, interpolated (s).
    pub t_entry: Option<Real>,
    /// Keel velocity at entry (m/s, downward positive).
    pub v_entry: Option<Real>,
    /// Per sensor: peak pressure (Pa) and its time (s).
    pub sensor_peaks: Vec<(Real, Real)>,
    /// Per sensor: the reading after the last step (Pa).
    pub sensor_values: Vec<Real>,
    /// Pressure solves that did not reach the tolerance, in all.
    pub ppe_failures: usize,
    /// Fluid particles put back inside the tank or outside a body, in all.
    pub wall_corrections: usize,
    /// Consecutive non-converged pressure solves at the last step.
    pub failures_in_row: usize,
    /// The largest speed of an interior fluid particle ([`super::view::interior_test`]) after
    /// any step that moved the fluid (m/s): the flow speed an effective sound speed of the PPE
    /// must stay well above.
    pub max_interior_speed: Real,
    /// The pressure profiles along the body taken so far (`output.profiles`).
    pub profiles: Vec<super::profiles::Profile>,
    /// The outline pressure of each step of the `output.pressure_map` window so far.
    pub pressure_map: Vec<super::pressure_map::MapStep>,
}

impl Records {
    /// Nothing recorded yet, for `sensors` sensors.
    pub fn new(sensors: usize) -> Self {
        Records {
            sensor_peaks: vec![(0.0, 0.0); sensors],
            sensor_values: vec![0.0; sensors],
            ..Records::default()
        }
    }
}
