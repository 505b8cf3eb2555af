//! A rigid body's state and motion, per unit width.
//!
//! Newton's law for the centre of gravity, eq. (12), M dV_G/dt = M g + F, and for the rotation
//! I dω/dt = M_G, each only for the degrees of freedom listed in `dofs`; the others stay fixed.
//! `prescribed` motion follows a given velocity.

use super::geometry::{WallPoint, lay_outline, offset_inward, wall_layer};
use super::sensors::Sensor;
use crate::io::case::Dof;
use crate::math::{Real, Vector};
use crate::particles::{Kind, Particles};

/// The spray-root speed of [`RigidBody::wetting_speed`] is bounded at its value for a side this
/// flat (degrees above the horizontal); a side leaving the keel at or below the horizontal
/// slams flat and keeps limiting the step at that bound while the body is in the water.
pub const FLAT_SIDE_DEG: Real = 1.0;

/// How a body moves.
#[derive(Clone, Debug)]
pub enum Motion {
    /// Free in the listed degrees of freedom, under gravity and the fluid force.
    Free(Vec<Dof>),
    /// Prescribed velocity: a table of (t, vx, vy), linearly interpolated (one row: constant).
    Prescribed(Vec<(Real, Real, Real)>),
}

/// A rigid body: its outline, mass properties, state and sensors.
#[derive(Clone, Debug)]
pub struct RigidBody {
    /// Outline polygon in the body frame, counter-clockwise (m).
    pub outline: Vec<Vector>,
    /// The keel, in the body frame (m).
    pub keel: Vector,
    /// Mass per unit width (kg/m).
    pub mass: Real,
    /// Moment of inertia about the centre of gravity per unit width (kg·m²/m).
    pub inertia: Real,
    /// Centre of gravity in the body frame (m).
    pub cog_local: Vector,
    /// Centre of gravity position (m).
    pub x: Vector,
    /// Rotation angle, counter-clockwise (rad).
    pub theta: Real,
    /// Velocity of the centre of gravity (m/s).
    pub v: Vector,
    /// Angular velocity (rad/s).
    pub omega: Real,
    /// Motion mode.
    pub motion: Motion,
    /// Sensors.
    pub sensors: Vec<Sensor>,
    /// Last hydrodynamic force per unit width (N/m).
    pub force: Vector,
    /// Last hydrodynamic moment about the centre of gravity (N·m/m).
    pub moment: Real,
    /// The piece of outline of each wall particle, in creation order.
    pub elements: Vec<WallPoint>,
    /// The pressure on the outline at each element, from the last pressure solve (Pa); see
    /// [`super::fluid`].
    pub wall_pressure: Vec<Real>,
    /// Stable id of the body's first wall particle; wall particle k has id `first_id + k`.
    pub first_id: u32,
}

impl RigidBody {
    /// The reading of `sensor`: the mean pressure on the outline over the body's wall
    /// elements whose outline points lie within the sensor's radius of its place (0 when there
    /// are none), summed in outline order.
    pub fn sensor_reading(&self, sensor: &Sensor) -> Real {
        let (mut sum, mut n) = (0.0, 0usize);
        for (e, &p) in self.elements.iter().zip(&self.wall_pressure) {
            if (e.surface - sensor.local).norm() <= sensor.radius {
                sum += p;
                n += 1;
            }
        }
        if n > 0 { sum / n as Real } else { 0.0 }
    }

    /// The index in `elements` (and `wall_pressure`) of the wall particle of stable id `id`.
    #[inline]
    pub fn element_of(&self, id: u32) -> usize {
        (id - self.first_id) as usize
    }

    /// Body-frame → world position.
    #[inline]
    pub fn to_world(&self, local: Vector) -> Vector {
        self.x + (local - self.cog_local).rotated(self.theta)
    }

    /// World position → body frame.
    #[inline]
    pub fn to_local(&self, world: Vector) -> Vector {
        (world - self.x).rotated(-self.theta) + self.cog_local
    }

    /// Rigid velocity at a body-frame point.
    #[inline]
    pub fn velocity_at(&self, local: Vector) -> Vector {
        self.v + self.omega * (local - self.cog_local).rotated(self.theta).perp()
    }

    /// The outline in world coordinates.
    pub fn world_outline(&self) -> Vec<Vector> {
        self.outline.iter().map(|p| self.to_world(*p)).collect()
    }

    /// Wagner's wetting speed ċ = (π/2)·V/tan α on the flatter of the body's two sides from
    /// the keel, V the keel's downward speed and α the side's angle above the horizontal in the
    /// world frame where Wagner's wetted half-width ends; zero while the keel is more than
    /// `reach` above `surface` or rising. This is the speed at which the spray root runs along
    /// the body, twice it the jet's: the fastest thing in a water entry, which the time step
    /// must follow (see `Simulation::next_dt`).
    ///
    /// Wagner's wetted half-width at the keel's depth ζ below `surface` reaches the point of
    /// the outline at height (π/2)ζ above the keel (for a wedge c = (π/2)ζ/tan β exactly; for
    /// a circle of radius R the slope there gives 0.89 of Wagner's V√(R/ζ)). Each side is walked
    /// from the keel along its edges that rise and head outward to the edge holding that
    /// height, whose slope is α. A side whose such edges end below it (a wedge's chine, a
    /// section's widest point) no longer counts: the flow separates there and no spray root
    /// runs along it any more. A side that leaves the keel at or below the horizontal slams
    /// flat rather than wets (Wagner's c is unbounded there): it counts while the keel is in
    /// the water, and every speed is bounded at its value for a [`FLAT_SIDE_DEG`] side.
    pub fn wetting_speed(&self, surface: Real, reach: Real) -> Real {
        let k = self.lowest_corner();
        let low = self.outline[k];
        let keel = self.to_world(low);
        let v = -self.velocity_at(low).y;
        if keel.y > surface + reach || v <= 0.0 {
            return 0.0;
        }
        let depth = surface - keel.y;
        let n = self.outline.len();
        let tan_flat = FLAT_SIDE_DEG.to_radians().tan();
        let at = |m: usize| (self.outline[m % n] - low).rotated(self.theta);
        let mut tan_min = Real::MAX;
        // Forward (k, k+1, …) and backward (k, k−1, …) along the outline.
        for step in [1, n - 1] {
            let mut start = Vector::ZERO;
            let outward = at(k + step).x.signum();
            for e in 1..n {
                let end = at(k + e * step);
                let (rise, run) = (end.y - start.y, (end.x - start.x).abs());
                if e > 1 && (end.x - start.x) * outward <= 0.0 {
                    break; // the side turns back: its widest point
                }
                let tan = (rise / run.max(Real::MIN_POSITIVE)).max(0.0);
                if rise <= 0.0 {
                    // At the keel: a side at or below the horizontal slams flat.
                    if e == 1 {
                        tan_min = tan_min.min(0.0);
                    }
                    break;
                }
                if depth < std::f64::consts::FRAC_2_PI * end.y {
                    tan_min = tan_min.min(tan);
                    break;
                }
                start = end;
            }
        }
        if tan_min == Real::MAX {
            return 0.0;
        }
        // A side at or below the horizontal would slam flat: bound the speed at a 1° side.
        std::f64::consts::FRAC_PI_2 * v / tan_min.max(tan_flat)
    }

    /// The index of the outline's corner lowest in the world frame: the keel, unless the body
    /// has turned so far that another corner is lower.
    pub fn lowest_corner(&self) -> usize {
        let mut k = self
            .outline
            .iter()
            .position(|q| (*q - self.keel).norm2() == 0.0)
            .unwrap_or(0);
        // Another corner takes over only when lower by more than rounding: a side turned
        // level with the keel leaves the keel the lowest point.
        let size = self
            .outline
            .iter()
            .map(|q| (*q - self.keel).norm())
            .fold(0.0, Real::max);
        let mut y = self.to_world(self.outline[k]).y - 1e-9 * size;
        for (m, q) in self.outline.iter().enumerate() {
            let ym = self.to_world(*q).y;
            if ym < y {
                (k, y) = (m, ym);
            }
        }
        k
    }

    /// The lowest point of the outline in world coordinates ([`RigidBody::lowest_corner`]):
    /// the keel while the body has not turned far. Its crossing of the calm surface is the
    /// entry, and it is the `keel_y` column.
    pub fn keel_world(&self) -> Vector {
        self.to_world(self.outline[self.lowest_corner()])
    }

    /// Adds the body's particles to `p`, with body index `id`: the wall layer `depth` inside the
    /// outline (0: on it), each wall particle with the piece of outline it stands for
    /// ([`super::geometry::wall_elements`]); then `layers` dummy layers at every l0 further in.
    pub fn add_particles(
        &mut self,
        p: &mut Particles,
        id: u32,
        l0: Real,
        layers: usize,
        depth: Real,
    ) {
        // A checked case's section has room for its layers (`Case::check`).
        self.elements = wall_layer(&self.outline, depth, l0).expect("a checked section");
        self.first_id = p.len() as u32;
        self.wall_pressure = vec![0.0; self.elements.len()];
        let add = |pts: Vec<Vector>, kind: Kind, p: &mut Particles| {
            for q in pts {
                p.push(self.to_world(q), kind, id);
                let i = p.len() - 1;
                p.local[i] = q;
                p.vel[i] = self.velocity_at(q);
            }
        };
        let wall = self.elements.iter().map(|e| e.wall).collect();
        add(wall, Kind::Wall, p);
        for k in 1..=layers {
            match offset_inward(&self.outline, depth + k as Real * l0) {
                Some(poly) => add(lay_outline(&poly, l0), Kind::Dummy, p),
                None => break,
            }
        }
    }

    /// The velocity the motion mode prescribes at time `t` (prescribed motion only).
    pub(super) fn prescribed_velocity(table: &[(Real, Real, Real)], t: Real) -> Vector {
        if table.len() == 1 || t <= table[0].0 {
            return Vector::new(table[0].1, table[0].2);
        }
        let k = table.partition_point(|r| r.0 < t);
        if k >= table.len() {
            let r = table[table.len() - 1];
            return Vector::new(r.1, r.2);
        }
        let (a, b) = (table[k - 1], table[k]);
        let s = (t - a.0) / (b.0 - a.0);
        Vector::new(a.1 + s * (b.1 - a.1), a.2 + s * (b.2 - a.2))
    }

    /// Moves the body by one step (the explicit part): Xⁿ⁺¹ = Xⁿ + Δt Vⁿ + ½ Δt² Aⁿ and
    /// θⁿ⁺¹ = θⁿ + Δt ωⁿ + ½ Δt² ω̇ⁿ for a free body, Aⁿ = g + Fⁿ/M and ω̇ⁿ = M_Gⁿ/I its
    /// acceleration under the last step's force, in its free degrees of freedom; a prescribed
    /// body moves with its velocity, Xⁿ⁺¹ = Xⁿ + Δt Vⁿ.
    ///
    /// The ½ Δt² Aⁿ term (a choice; the paper does not state its update) makes the fall through
    /// air exact whatever the step, since the acceleration there is g: with Xⁿ + Δt Vⁿ alone the
    /// body lags the exact fall by ½ g t Δt, which delays the entry in proportion to the step.
    /// In the water it adds Δt²·|F|/(2M) per step, small beside the step's Δt·|V|.
    pub fn advance_position(&mut self, dt: Real, gravity: Vector) {
        let mut dx = dt * self.v;
        self.theta += dt * self.omega;
        if let Motion::Free(dofs) = &self.motion {
            let half = 0.5 * dt * dt;
            let a = gravity + (1.0 / self.mass) * self.force;
            if dofs.contains(&Dof::X) {
                dx.x += half * a.x;
            }
            if dofs.contains(&Dof::Y) {
                dx.y += half * a.y;
            }
            if dofs.contains(&Dof::Rotation) {
                self.theta += half * self.moment / self.inertia;
            }
        }
        self.x += dx;
    }

    /// The acceleration of the centre of gravity and the angular acceleration over the step of
    /// length `dt` ending at `t`: a free body's under the last step's force and moment, in its
    /// free degrees of freedom (the acceleration its position was advanced with); a prescribed
    /// body's from its velocity at `t`.
    pub fn acceleration(&self, dt: Real, t: Real, gravity: Vector) -> (Vector, Real) {
        match &self.motion {
            Motion::Free(dofs) => {
                let a = gravity + (1.0 / self.mass) * self.force;
                let free = |d: Dof, v: Real| if dofs.contains(&d) { v } else { 0.0 };
                (
                    Vector::new(free(Dof::X, a.x), free(Dof::Y, a.y)),
                    free(Dof::Rotation, self.moment / self.inertia),
                )
            }
            Motion::Prescribed(table) => (
                (1.0 / dt) * (Self::prescribed_velocity(table, t) - self.v),
                0.0,
            ),
        }
    }

    /// Updates the velocity from gravity and the force/moment at the end of the step ending at
    /// time `t`.
    pub fn advance_velocity(&mut self, dt: Real, t: Real, gravity: Vector) {
        match &self.motion {
            Motion::Free(dofs) => {
                let a = gravity + (1.0 / self.mass) * self.force;
                if dofs.contains(&Dof::X) {
                    self.v.x += dt * a.x;
                }
                if dofs.contains(&Dof::Y) {
                    self.v.y += dt * a.y;
                }
                if dofs.contains(&Dof::Rotation) {
                    self.omega += dt * self.moment / self.inertia;
                }
            }
            Motion::Prescribed(table) => {
                self.v = Self::prescribed_velocity(table, t);
                self.omega = 0.0;
            }
        }
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::body::geometry::{polygon_properties, wedge_outline};

    #[test]
    fn wetting_speed_follows_each_side_until_its_chine_wets() {
        // 30° wedge tilted by 20°: left side at 10°, right at 50°; B = 0.5 m.
        let outline = wedge_outline(30.0, 0.5, 20.0);
        let mut b = test_body(outline.clone());
        b.v = Vector::new(0.0, -3.0);
        let h = |q: Vector| (q - outline[0]).y;
        let (h_left, h_right) = (h(outline[2]), h(outline[1]));
        assert!(h_left < h_right);
        let c = |tan_deg: Real| std::f64::consts::FRAC_PI_2 * 3.0 / tan_deg.to_radians().tan();
        // Above the water by more than the reach: no limit.
        assert_eq!(b.wetting_speed(-0.1, 0.01), 0.0);
        // Just entered: the flatter (left, 10°) side sets the speed.
        assert!((b.wetting_speed(0.001, 0.01) - c(10.0)).abs() < 1e-9);
        // The left chine has wetted (depth above (2/π) h_left): the right side (50°) sets it.
        let s = std::f64::consts::FRAC_2_PI;
        assert!((b.wetting_speed(1.01 * s * h_left, 0.01) - c(50.0)).abs() < 1e-9);
        // Both chines wet: no spray root left on the body.
        assert_eq!(b.wetting_speed(1.01 * s * h_right, 0.01), 0.0);
        // Rising: no limit.
        b.v = Vector::new(0.0, 1.0);
        assert_eq!(b.wetting_speed(0.001, 0.01), 0.0);
        // Rotated by another 10°, the left side lies flat: it keeps the (bounded) limit however
        // deep the keel is.
        b.v = Vector::new(0.0, -3.0);
        b.theta = 10f64.to_radians();
        assert!((b.wetting_speed(0.05, 0.01) - c(FLAT_SIDE_DEG)).abs() < 1e-6);
    }

    /// A body of unit mass and inertia at rest at the origin, free to move vertically, its
    /// keel the outline's first point.
    pub(in crate::body) fn test_body(outline: Vec<Vector>) -> RigidBody {
        RigidBody {
            keel: outline[0],
            outline,
            mass: 1.0,
            inertia: 1.0,
            cog_local: Vector::ZERO,
            x: Vector::ZERO,
            theta: 0.0,
            v: Vector::ZERO,
            omega: 0.0,
            motion: Motion::Free(vec![Dof::Y]),
            sensors: Vec::new(),
            force: Vector::ZERO,
            moment: 0.0,
            elements: Vec::new(),
            wall_pressure: Vec::new(),
            first_id: 0,
        }
    }

    /// The 30° wedge of water's density, its centre of gravity at (1, 2) m.
    pub(in crate::body) fn falling_wedge() -> RigidBody {
        let mut b = test_body(wedge_outline(30.0, 0.5, 0.0));
        let (area, cog, polar) = polygon_properties(&b.outline);
        (b.mass, b.inertia, b.cog_local) = (1000.0 * area, 1000.0 * polar, cog);
        b.x = Vector::new(1.0, 2.0);
        b
    }

    #[test]
    fn a_fall_through_air_is_exact_at_any_step() {
        let g = Vector::new(0.0, -9.8);
        for (dt, steps) in [(0.0005, 640), (0.002, 160), (0.01, 32)] {
            let mut b = falling_wedge();
            for _ in 0..steps {
                b.advance_position(dt, g);
                b.advance_velocity(dt, 0.0, g);
            }
            let t = dt * steps as Real;
            let drop = 2.0 - b.x.y;
            assert!(
                (drop - 0.5 * 9.8 * t * t).abs() < 1e-12,
                "dt {dt}: fell {drop} m"
            );
            assert!((b.v.y + 9.8 * t).abs() < 1e-12);
            assert_eq!(b.x.x, 1.0, "x is not a free degree of freedom");
        }
        // A prescribed body moves with its velocity alone.
        let mut b = falling_wedge();
        b.motion = Motion::Prescribed(vec![(0.0, 0.0, -1.0)]);
        b.v = Vector::new(0.0, -1.0);
        b.advance_position(0.01, g);
        assert!((b.x.y - (2.0 - 0.01)).abs() < 1e-15);
    }
}
