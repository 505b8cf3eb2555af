//! Pressure sensors on a body's sides, moving with it; [`super::RigidBody::sensor_reading`]
//! reads one.

use crate::math::{Real, Vector};

/// A pressure sensor on a body side, moving with the body.
#[derive(Clone, Debug)]
pub struct Sensor {
    /// Name (the `p_<name>` column).
    pub name: String,
    /// Position in the body frame (m).
    pub local: Vector,
    /// Averaging radius (m).
    pub radius: Real,
}
