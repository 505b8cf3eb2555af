//! The time-step policy: the length of each step, from the case's `[time]` settings and the
//! state. It depends only on the state and the time, so a resumed run chooses the same steps.

use super::view::{View, fastest, interior_test};
use crate::body;
use crate::io::case::{Case, TimeSpec};
use crate::math::Real;
use crate::neighbors::Neighbors;
use crate::parallel::PARTICLES_PER_TASK;
use crate::particles::{Kind, NO_BODY, Particles};
use rayon::prelude::*;

/// The time-step policy of a case.
#[derive(Clone, Debug)]
pub struct StepPolicy {
    time: TimeSpec,
    l0: Real,
    /// The calm water level (m).
    surface: Real,
}

/// The step `dt` shortened to land on the end time, `rest` ahead, without a sliver of a step:
/// the pressure of a projection step scales with 1/dt where the velocity field is not yet
/// compatible with a moving wall, and the density term of the source with 1/dt², so what
/// remains of the run below two steps is split into two equal halves. A rest within a
/// millionth of dt of one step (the time's accumulated rounding) is one step: halving it would
/// change the step, and with it the pressure, for nothing (a body held in still water read
/// 1.7–1.9 times its force in two such half steps).
fn land_on_end(dt: Real, rest: Real) -> Real {
    if rest <= dt * (1.0 + 1e-6) {
        rest
    } else if rest < 2.0 * dt {
        0.5 * rest
    } else {
        dt
    }
}

impl StepPolicy {
    /// The policy of a checked case.
    pub fn new(case: &Case) -> Self {
        StepPolicy {
            time: case.time.clone(),
            l0: case.particles.l0,
            surface: case.surface_level(),
        }
    }

    /// The length of the next step from time `t`: the case's fixed dt, or for `dt = "auto"`
    /// min(dt_max, courant · l0 / u_max) with u_max the largest speed of interior fluid
    /// particles (full support, off the free surface and its neighbours, not touching a body:
    /// jets and splashes are left out), of the particles of bodies near fluid and, for a body
    /// whose keel is in the water, of its spray root (Wagner's wetting speed,
    /// [`crate::body::RigidBody::wetting_speed`]), shortened to land on the end time in steps
    /// of at least about half that length. The spray root matters most: the impact pressure
    /// goes wrong when it crosses too large a part of l0 in a step (see docs/method.md).
    /// While every body is in the air (`time.dt_max_air`, see [`StepPolicy::air_step`]) the
    /// bound is the air step in place of dt_max, and the bodies' particles do not count.
    pub fn next_dt(&self, s: View, t: Real) -> Real {
        let tm = &self.time;
        if !tm.adaptive() {
            return tm.dt_max();
        }
        let p = s.particles;
        let n_full = 0.95 * s.stepper.reference.n0;
        let air = self.air_step(s);
        let cap = air.unwrap_or(tm.dt_max);
        // In the air no body particle has fluid within reach: their speeds do not count.
        let near = match air {
            Some(_) => vec![false; s.bodies.list.len()],
            None => bodies_near_fluid(s, tm.dt_max),
        };
        let interior = interior_test(p, s.stepper, n_full);
        let counts = |i: usize| match p.kind[i] {
            Kind::Fluid => interior(i),
            _ => p.body[i] != NO_BODY && near[p.body[i] as usize],
        };
        let umax = fastest(p, counts);
        let reach = s.stepper.reference.re;
        let umax = s
            .bodies
            .list
            .iter()
            .map(|b| b.wetting_speed(self.surface, reach))
            .fold(umax, Real::max);
        let dt = if umax > 0.0 {
            (tm.courant * self.l0 / umax).min(cap)
        } else {
            cap
        };
        land_on_end(dt, tm.end - t).max(1e-6 * tm.dt_max)
    }

    /// With `time.dt_max_air` above `dt_max` and every body free and in the air, the longest
    /// step the bodies allow, at most `dt_max_air`; `None` otherwise.
    ///
    /// In a step of length τ the gap between a body and the fluid closes by at most
    /// s τ + ½ a τ², with s = |V| + |ω| R + u_f and a = |g| + |F|/M + (|M_G|/I + ω²) R: R the
    /// largest distance of the body's outline from its centre of gravity, F and M_G the last
    /// step's force and moment (zero in the air), u_f the speed of the fastest fluid particle.
    /// A body is in the air when its gap ([`body::gaps_to_fluid`], a lower bound) exceeds the
    /// reach of the neighbour lists, max(r_e, r_e,lap), by more than that closing in a step of
    /// `dt_max`, and its step is then the longest τ that keeps the closing within the gap less
    /// the reach. So nothing in the air comes within reach of the fluid during the step, the
    /// body's fall is exact at any step ([`body::RigidBody::advance_position`]), and the step
    /// shrinks towards `dt_max` as the body nears the water: the time spent falling through
    /// air is set by the fluid's own Courant condition and `dt_max_air`.
    pub fn air_step(&self, s: View) -> Option<Real> {
        let tm = &self.time;
        let cap = tm.dt_max_air.filter(|&c| c > tm.dt_max)?;
        // A body touching the fluid is within reach: no need for the gaps (most steps of a
        // run in the water).
        if s.bodies.list.is_empty() || a_body_touches_fluid(s) {
            return None;
        }
        // The fluid may close the gap too, at up to its fastest particle's speed.
        let p = s.particles;
        let u_fluid = (0..p.len())
            .into_par_iter()
            .with_min_len(PARTICLES_PER_TASK)
            .filter(|&i| p.kind[i] == Kind::Fluid)
            .map(|i| p.vel[i].norm())
            .reduce(|| 0.0, Real::max);
        self.out_of_reach_for(s, u_fluid).map(|tau| tau.min(cap))
    }

    /// With `time.hold_still_water`, the length of a step from time `t` that holds the fluid
    /// at rest ([`Stepper::hold`]); `None` once the fluid must be stepped. The water is held
    /// while it has never been stepped and every body is free and in the air by the test of
    /// [`StepPolicy::air_step`] with the fluid at rest (u_f = 0); the step is the longest that
    /// keeps every body out of reach, cut to end on the next frame time (a multiple of
    /// `time.output_interval`) or the end time. With a fixed `time.dt` it is that step, held
    /// while it keeps every body out of reach. The bodies' fall is exact at any step
    /// ([`body::RigidBody::advance_position`]), so a held run reaches the water at the same
    /// time and speed as one that steps the fluid through the fall.
    pub fn held_step(&self, s: View, t: Real) -> Option<Real> {
        let tm = &self.time;
        if !tm.hold_still_water || s.stepper.fluid_stepped() || s.bodies.list.is_empty() {
            return None;
        }
        let rest = tm.end - t;
        if rest <= 0.0 {
            return None;
        }
        let tau = self.out_of_reach_for(s, 0.0)?;
        if !tm.adaptive() {
            return (tau >= tm.dt_max()).then(|| tm.dt_max().min(rest));
        }
        // The next frame time after t, with the time loop's tolerance for being on one.
        let every = tm.output_interval;
        let next_frame = (((t + 1e-9 * tm.dt_max()) / every).floor() + 1.0) * every;
        Some(tau.min(next_frame - t).min(rest))
    }

    /// With every body free and farther from the fluid than the neighbour reach plus what the
    /// gap can close in a step of `dt_max`, the longest step that keeps each out of reach
    /// (infinite without fluid); `None` otherwise. `u_fluid` bounds the fluid's speed. See
    /// [`StepPolicy::air_step`].
    fn out_of_reach_for(&self, s: View, u_fluid: Real) -> Option<Real> {
        let dt_max = self.time.dt_max;
        let bodies = &s.bodies.list;
        let re = &s.stepper.reference;
        let reach = re.re.max(re.re_lap);
        let g = s.bodies.gravity.norm();
        let gaps = body::gaps_to_fluid(bodies, s.particles);
        let mut dt = Real::INFINITY;
        for (b, gap) in bodies.iter().zip(gaps) {
            if !matches!(b.motion, body::Motion::Free(_)) {
                return None;
            }
            let r = b
                .outline
                .iter()
                .map(|q| (*q - b.cog_local).norm())
                .fold(0.0, Real::max);
            let s = b.v.norm() + b.omega.abs() * r + u_fluid;
            let a =
                g + b.force.norm() / b.mass + (b.moment.abs() / b.inertia + b.omega * b.omega) * r;
            let room = gap - reach;
            if room == Real::INFINITY {
                continue; // no fluid at all
            }
            if s * dt_max + 0.5 * a * dt_max * dt_max >= room {
                return None;
            }
            // The positive root of ½ a τ² + s τ = room, written without cancellation.
            let tau = 2.0 * room / (s + (s * s + 2.0 * a * room).sqrt());
            dt = dt.min(tau);
        }
        Some(dt)
    }
}

/// For each body, whether its speed must limit the time step: it has a wall particle with a
/// fluid neighbour (in the neighbour lists of the last step, radius max(r_e, r_e,lap)), or it
/// moves fast enough to cover half of r_e in one step of `dt_max`. A body moving through air
/// farther than that from any fluid cannot reach the fluid within the step, and its particles
/// interact with nothing, so its speed does not shorten the step (a free fall then takes
/// fewer steps).
fn bodies_near_fluid(s: View, dt_max: Real) -> Vec<bool> {
    let (p, nb) = (s.particles, &s.stepper.nb);
    let reach = 0.5 * s.stepper.reference.re;
    let mut near: Vec<bool> = s
        .bodies
        .list
        .iter()
        .map(|b| {
            let corner = b.outline.iter().map(|q| q.norm()).fold(0.0, Real::max);
            (b.v.norm() + b.omega.abs() * 2.0 * corner) * dt_max > reach
        })
        .collect();
    if nb.offsets.len() != p.len() + 1 {
        return vec![true; near.len()];
    }
    for i in 0..p.len() {
        let b = p.body[i];
        if b != NO_BODY && !near[b as usize] && wall_touches_fluid(p, nb, i) {
            near[b as usize] = true;
        }
    }
    near
}

/// Whether some body has a wall particle with a fluid neighbour in the last step's lists
/// (false before the first lists are built).
fn a_body_touches_fluid(s: View) -> bool {
    let (p, nb) = (s.particles, &s.stepper.nb);
    nb.offsets.len() == p.len() + 1
        && (0..p.len())
            .into_par_iter()
            .with_min_len(PARTICLES_PER_TASK)
            .any(|i| p.body[i] != NO_BODY && wall_touches_fluid(p, nb, i))
}

/// Whether particle `i` is a wall particle with a fluid neighbour in the lists `nb`.
fn wall_touches_fluid(p: &Particles, nb: &Neighbors, i: usize) -> bool {
    p.kind[i] == Kind::Wall
        && nb.j[nb.range(i)]
            .iter()
            .any(|&j| p.kind[j as usize] == Kind::Fluid)
}

#[cfg(test)]
mod tests {
    use super::land_on_end;

    #[test]
    fn the_end_is_met_in_whole_or_halved_steps_and_rounding_is_one_step() {
        assert_eq!(land_on_end(0.5, 3.0), 0.5);
        assert_eq!(land_on_end(0.5, 0.75), 0.375);
        assert_eq!(land_on_end(0.5, 0.3), 0.3);
        // What 2000 steps of 0.0005 s leave before t = 1 s: one step, not two halves.
        let mut t = 0.0;
        for _ in 0..1999 {
            t += 0.0005;
        }
        let rest = 1.0 - t;
        assert!(rest > 0.0005, "{rest}");
        assert_eq!(land_on_end(0.0005, rest), rest);
        assert_eq!(land_on_end(0.0005, 0.0005 * 1.01), 0.5 * 0.0005 * 1.01);
    }
}
