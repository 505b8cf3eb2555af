//! Pressure sensors on a body's sides, moving with it.

use super::rigid::RigidBody;
use crate::math::{Real, Vector};
use crate::particles::{Kind, Particles};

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

impl Sensor {
    /// The reading of the sensor at `at`, its place in the world frame: the mean pressure on
    /// the outline of `body`, index `id`, over the points of its wall elements within the
    /// sensor's radius (0 when there are none), taken in particle order.
    pub fn read(&self, at: Vector, p: &Particles, body: &RigidBody, id: u32) -> Real {
        let (mut sum, mut n) = (0.0, 0usize);
        for i in 0..p.len() {
            if p.body[i] != id || p.kind[i] != Kind::Wall {
                continue;
            }
            let e = body.element_of(p.id[i]);
            if (body.to_world(body.elements[e].surface) - at).norm() <= self.radius {
                sum += body.wall_pressure[e];
                n += 1;
            }
        }
        if n > 0 { sum / n as Real } else { 0.0 }
    }
}
