//! The simulation in memory: particles built from the case, one step with its checks, and the
//! [`State`] it exposes and restores.

use super::health;
use super::state::{BodyState, Records, State, VERSION};
use super::timestep::StepPolicy;
use super::view::{self, View};
use crate::body::{self, Bodies};
use crate::boundary;
use crate::io::case::Case;
use crate::math::{Real, Vector};
use crate::particles::{Kind, NO_BODY, Particles};
use crate::step::{StepStats, Stepper};

/// A simulation in memory: the case, the particles, the bodies and the stepper, at a time.
pub struct Simulation {
    pub(super) case: Case,
    pub(super) particles: Particles,
    pub(super) stepper: Stepper,
    pub(super) bodies: Bodies,
    pub(super) policy: StepPolicy,
    /// Simulated time (s).
    pub(super) t: Real,
    /// Length of the last step (s).
    pub(super) dt: Real,
    /// Statistics of the last step.
    pub(super) last: StepStats,
    pub(super) records: Records,
}

impl Simulation {
    /// Builds the particles of a checked case: tank walls, then fluid blocks.
    pub fn new(case: Case) -> Self {
        let l0 = case.particles.l0;
        let rmax = l0 * case.particles.re.max(case.particles.re_laplacian);
        let mut particles = Particles::default();
        let list = body::from_case(&case);
        let depths: Vec<Real> = case.body.iter().map(|b| b.wall_layer.depth(l0)).collect();
        let outlines: Vec<Vec<Vector>> = list.iter().map(|b| b.world_outline()).collect();
        // Fluid is laid at least 0.75 l0 from a body's wall layer.
        let blocked = |q: Vector| {
            outlines
                .iter()
                .zip(&depths)
                .any(|(o, d)| body::inside(o, q) || body::distance_to_outline(o, q) < 0.75 * l0 - d)
        };
        for b in &case.fluid {
            boundary::add_block(&mut particles, l0, b.x, b.y, blocked);
        }
        boundary::add_tank(&mut particles, l0, rmax, case.tank.width, case.tank.height);
        let mut bodies = Bodies {
            list: Vec::new(),
            gravity: Vector::new(0.0, -case.physics.gravity),
            density: case.physics.density,
        };
        for (k, mut b) in list.into_iter().enumerate() {
            b.add_particles(
                &mut particles,
                k as u32,
                l0,
                boundary::dummy_layers(l0, rmax),
                depths[k],
            );
            bodies.list.push(b);
        }
        let nsensors = bodies.list.iter().map(|b| b.sensors.len()).sum();
        let mut sim = Simulation {
            stepper: Stepper::new(&case),
            policy: StepPolicy::new(&case),
            case,
            particles,
            bodies,
            t: 0.0,
            dt: 0.0,
            last: StepStats::default(),
            records: Records::new(nsensors),
        };
        if sim.held_step().is_some() {
            sim.make_hydrostatic();
        }
        // The number density of the particles as laid out, eq. (5), for what is written before
        // the fluid's first step (the first frame, the held steps); every step computes it anew
        // at r*. The lists of a checked case always build; were they not to, it stays zero.
        if let Ok(nb) = crate::neighbors::build(&sim.particles, &sim.stepper.reference) {
            sim.particles.n = crate::operators::number_density(&nb);
        }
        sim
    }

    /// The resolved case.
    pub fn case(&self) -> &Case {
        &self.case
    }

    /// All particles.
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The rigid bodies.
    pub fn bodies(&self) -> &Bodies {
        &self.bodies
    }

    /// The time stepper.
    pub fn stepper(&self) -> &Stepper {
        &self.stepper
    }

    /// Simulated time (s).
    pub fn time(&self) -> Real {
        self.t
    }

    /// Length of the last step (s).
    pub fn dt(&self) -> Real {
        self.dt
    }

    /// Statistics of the last step.
    pub fn last(&self) -> StepStats {
        self.last
    }

    /// Entry time: the keel crossing the calm surface, interpolated (s).
    pub fn t_entry(&self) -> Option<Real> {
        self.records.t_entry
    }

    /// Keel velocity at entry (m/s, downward positive).
    pub fn v_entry(&self) -> Option<Real> {
        self.records.v_entry
    }

    /// Per sensor: peak pressure (Pa) and its time (s).
    pub fn sensor_peaks(&self) -> &[(Real, Real)] {
        &self.records.sensor_peaks
    }

    /// Pressure solves that did not reach the tolerance, in all.
    pub fn ppe_failures(&self) -> usize {
        self.records.ppe_failures
    }

    /// Fluid particles put back inside the tank or outside a body, in all (see
    /// `boundary::keep_inside_tank`, `body::keep_outside_bodies`).
    pub fn wall_corrections(&self) -> usize {
        self.records.wall_corrections
    }

    /// Consecutive non-converged pressure solves at the last step.
    pub fn failures_in_row(&self) -> usize {
        self.records.failures_in_row
    }

    /// The length of the next step ([`StepPolicy::next_dt`]).
    pub fn next_dt(&self) -> Real {
        self.policy.next_dt(self.view(), self.t)
    }

    /// The length of a step that holds the still water at rest, if the next one does
    /// ([`StepPolicy::held_step`]).
    fn held_step(&self) -> Option<Real> {
        self.policy.held_step(self.view(), self.t)
    }

    /// What the time-step policy and the health check read.
    pub(super) fn view(&self) -> View<'_> {
        View {
            particles: &self.particles,
            bodies: &self.bodies,
            stepper: &self.stepper,
        }
    }

    /// Advances one step and checks the result. The step runs on a worker of the thread pool
    /// ([`crate::parallel::on_workers`]).
    pub fn step(&mut self) -> Result<(), String> {
        crate::parallel::on_workers(|| self.advance())
    }

    /// [`Simulation::step`] on the calling thread.
    fn advance(&mut self) -> Result<(), String> {
        let held = self.held_step();
        let dt = held.unwrap_or_else(|| self.next_dt());
        self.dt = dt;
        let keel_before = self.bodies.list.first().map(|b| (b.keel_world().y, b.v.y));
        let st = if held.is_some() {
            self.stepper
                .hold(&mut self.particles, self.t, dt, &mut self.bodies)
        } else {
            self.stepper
                .step(&mut self.particles, self.t, dt, &mut self.bodies)?
        };
        self.t += dt;
        self.last = st;
        if held.is_none() {
            let u = view::max_interior_speed(&self.particles, &self.stepper);
            self.records.max_interior_speed = self.records.max_interior_speed.max(u);
        }
        let tank = &self.case.tank;
        self.records.wall_corrections +=
            boundary::keep_inside_tank(&mut self.particles, tank.width, tank.height);
        if !self.bodies.list.is_empty() {
            // The body pose is X^{n+1}, its velocity V^{n+1}: put its particles there.
            body::place_particles(&self.bodies.list, &mut self.particles);
            self.records.wall_corrections += body::keep_outside_bodies(
                &self.bodies.list,
                &mut self.particles,
                0.5 * self.case.particles.l0,
            );
            self.record_body(keel_before, dt);
            self.record_profiles();
            self.record_pressure_map();
        }
        let r = &mut self.records;
        if st.ppe_converged {
            r.failures_in_row = 0;
        } else {
            r.ppe_failures += 1;
            r.failures_in_row += 1;
            if r.failures_in_row >= self.case.pressure.max_failures {
                return Err(format!(
                    "the pressure solve failed to converge {} steps in a row (last relative residual {:.3e} after {} iterations) at t = {:.5} s",
                    r.failures_in_row, st.ppe_residual, st.ppe_iterations, self.t
                ));
            }
        }
        self.check_health()
    }

    /// [`health::check`] of the state after a step, and no two bodies touching
    /// ([`body::touching`], within 0.5 l0): contact between bodies is not modelled.
    pub(super) fn check_health(&self) -> Result<(), String> {
        health::check(&self.case, self.view(), self.dt, self.t)?;
        let l0 = self.case.particles.l0;
        if let Some((j, k)) = body::touching(&self.bodies.list, &self.particles, 0.5 * l0) {
            let name = |i: usize| self.case.body[i].name.clone().unwrap_or_default();
            return Err(format!(
                "step {}, t = {:.5} s: bodies '{}' and '{}' touch; contact between bodies is not modelled",
                self.stepper.steps,
                self.t,
                name(j),
                name(k)
            ));
        }
        Ok(())
    }

    /// Gives the still water held at rest (`time.hold_still_water`) its hydrostatic pressure,
    /// ρ g (H − y) below the calm level H, on the fluid and the tank's wall particles, when a
    /// new run starts with a held step (not when the first step already moves the fluid: a
    /// body that starts within reach leaves the run as it was without the hold). Dummy
    /// particles take theirs from the wall condition once the fluid is stepped. The first
    /// pressure solve then starts from this field instead of from zero, and its wall condition
    /// finds the dummy particles wet or dry from it (`pressure::assemble`).
    fn make_hydrostatic(&mut self) {
        let c = &self.case;
        let (rho_g, level) = (c.physics.density * c.physics.gravity, c.surface_level());
        let p = &mut self.particles;
        for i in 0..p.len() {
            if p.kind[i] != Kind::Dummy && p.body[i] == NO_BODY {
                p.p[i] = rho_g * (level - p.pos[i].y).max(0.0);
            }
        }
    }

    /// Entry detection and sensor peaks after a step.
    fn record_body(&mut self, before: Option<(Real, Real)>, dt: Real) {
        let level = self.case.surface_level();
        let b = &self.bodies.list[0];
        let r = &mut self.records;
        let (y1, v1) = (b.keel_world().y, b.v.y);
        if let (None, Some((y0, v0))) = (r.t_entry, before)
            && y0 > level
            && y1 <= level
        {
            let s = (y0 - level) / (y0 - y1);
            r.t_entry = Some(self.t - dt + s * dt);
            r.v_entry = Some(-(v0 + s * (v1 - v0)));
        }
        // Every body's sensors, in body order.
        let mut k = 0;
        for b in &self.bodies.list {
            for s in &b.sensors {
                let p = b.sensor_reading(s);
                r.sensor_values[k] = p;
                if p > r.sensor_peaks[k].0 {
                    r.sensor_peaks[k] = (p, self.t);
                }
                k += 1;
            }
        }
    }

    /// The state of the simulation at its time, from which [`Simulation::from_state`] resumes
    /// it to the bit.
    pub fn state(&self) -> State {
        State {
            version: VERSION,
            case: self.case.to_toml(),
            t: self.t,
            particles: self.particles.clone(),
            bodies: self.bodies.list.iter().map(BodyState::of).collect(),
            stepper: self.stepper.state(),
            records: self.records.clone(),
        }
    }

    /// The simulation in state `s`: the static parts (tank, body shapes, operator constants)
    /// rebuilt from its case, the rest taken from `s`. Refuses, in one line, a state of another
    /// format version or one that does not fit its case.
    pub fn from_state(s: State) -> Result<Simulation, String> {
        if s.version != VERSION {
            return Err(format!(
                "the state is of format {}, this version of mps reads format {VERSION}; rerun the case",
                s.version
            ));
        }
        let corrupt = |why: &str| format!("the checkpoint is corrupt: {why}");
        let case = Case::from_toml(&s.case).map_err(|e| format!("checkpoint case: {e}"))?;
        let mut sim = Simulation::new(case);
        let p = &s.particles;
        let n = p.len();
        let lengths = [
            p.vel.len(),
            p.p.len(),
            p.n.len(),
            p.kind.len(),
            p.surface.len(),
            p.body.len(),
            p.id.len(),
            p.local.len(),
        ];
        if n != sim.particles.len() || lengths.iter().any(|&l| l != n) {
            return Err(corrupt("its particles do not match its case"));
        }
        if s.bodies.len() != sim.bodies.list.len() {
            return Err(corrupt("its bodies do not match its case"));
        }
        let nbodies = s.bodies.len() as u32;
        if p.body.iter().any(|&b| b != NO_BODY && b >= nbodies) {
            return Err(corrupt("a particle belongs to no body of its case"));
        }
        let r = &s.records;
        let nsensors = sim.records.sensor_peaks.len();
        if r.sensor_peaks.len() != nsensors || r.sensor_values.len() != nsensors {
            return Err(corrupt("its sensors do not match its case"));
        }
        for (b, st) in sim.bodies.list.iter_mut().zip(&s.bodies) {
            st.apply(b);
        }
        sim.particles = s.particles;
        sim.stepper.restore(s.stepper, &sim.particles)?;
        sim.records = s.records;
        sim.t = s.t;
        Ok(sim)
    }
}
