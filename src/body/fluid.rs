//! The body's particles among the fluid's: placing them with the body, the pressure force on
//! it, its gap to the fluid, and fluid kept out of it.
//!
//! **Pressure on the outline** (documented choice). Wall particle j stands for the outline
//! point s_j of its element. When the wall layer lies inside the outline, its solved pressure
//! P_j is continued to s_j by the pressure gradient at a wall that moves with the body,
//! ∇P = ρ (g − a_w), which the fluid's momentum equation gives at a wall it cannot cross:
//!
//! P(s_j) = max(0, P_j + ρ (g − a_w)·(s_j − r_j)),  for P_j > 0 (a dry particle stays dry),
//!
//! with a_w = a_G + ω̇ × (s_j − r_G) − ω² (s_j − r_G) the acceleration of the wall there: a free
//! body's under the last step's force (the one its position was advanced with), a prescribed
//! body's from its velocity table. The continuation makes a held body's buoyancy that of its
//! outline, not of its wall layer's polygon, and the pressure the sensors and profiles read that
//! on the body's surface. On the outline, s_j = r_j and P(s_j) = P_j to the bit.
//!
//! **Force** (documented choice): the pressure integrated over the outline,
//! F = −Σ_j P(s_j) n_j Δs_j, with n_j the outward normal of the outline there and Δs_j the
//! length of outline the particle stands for: half the gaps to its neighbours along its edge,
//! and at a corner the halves of its end gaps on both edges, n_j Δs_j = ½(h n + h′ n′). The sum
//! is then the trapezoidal rule on every edge, and a hydrostatic pressure gives exactly the
//! buoyancy of the outline (see [`super::geometry::wall_elements`]). The moment about the
//! centre of gravity is M_G = Σ_j (s_j − r_G) × (−P(s_j) n_j Δs_j). The pairwise reaction of
//! eq. (3) is not used: with the default local-minimum gradient (see `step`) a uniform pressure
//! exerts no pair force, so the pairs carry only pressure differences and not the P·n·ds load
//! on the wall.

use super::geometry::{inside, nearest_on_outline};
use super::rigid::RigidBody;
use crate::math::{Real, Vector};
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Places every body particle rigidly at the body's pose and gives it the rigid velocity.
pub fn place_particles(bodies: &[RigidBody], p: &mut Particles) {
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.body.par_iter().zip(p.local.par_iter()))
        .with_min_len(crate::parallel::PARTICLES_PER_TASK)
        .for_each(|((pos, vel), (&b, &local))| {
            if b != crate::particles::NO_BODY {
                let body = &bodies[b as usize];
                *pos = body.to_world(local);
                *vel = body.velocity_at(local);
            }
        });
}

/// For each body, a lower bound on its distance to the nearest fluid particle: the distance
/// from each fluid particle to the bounding box of the body's outline, at its least. The
/// body's particles lie on and inside the outline, so none of them is nearer to any fluid
/// particle than this; for a wedge above calm water it is the keel's height above the
/// surface particles. A parallel minimum, exact in any order. Infinite without fluid.
pub fn gaps_to_fluid(bodies: &[RigidBody], p: &Particles) -> Vec<Real> {
    let boxes: Vec<[Real; 4]> = bodies
        .iter()
        .map(|b| {
            b.world_outline().iter().fold(
                [Real::MAX, Real::MAX, Real::MIN, Real::MIN],
                |[x0, y0, x1, y1], q| [x0.min(q.x), y0.min(q.y), x1.max(q.x), y1.max(q.y)],
            )
        })
        .collect();
    let n = boxes.len();
    (0..p.len())
        .into_par_iter()
        .with_min_len(crate::parallel::PARTICLES_PER_TASK)
        .fold(
            || vec![Real::INFINITY; n],
            |mut m, i| {
                if p.kind[i] == Kind::Fluid {
                    let x = p.pos[i];
                    for (g, [x0, y0, x1, y1]) in m.iter_mut().zip(&boxes) {
                        let dx = (x0 - x.x).max(x.x - x1).max(0.0);
                        let dy = (y0 - x.y).max(x.y - y1).max(0.0);
                        *g = g.min(dx.hypot(dy));
                    }
                }
                m
            },
        )
        .reduce(
            || vec![Real::INFINITY; n],
            |a, b| a.iter().zip(&b).map(|(x, y)| x.min(*y)).collect(),
        )
}

/// The pressure on the outline and the pressure force and moment of the fluid on each body,
/// after the solve of the step of length `dt` ending at `t` (see the module notes).
pub fn pressure_forces(
    bodies: &mut [RigidBody],
    p: &Particles,
    density: Real,
    gravity: Vector,
    dt: Real,
    t: Real,
) {
    // The wall's acceleration, before the last step's force is replaced.
    let accelerations: Vec<(Vector, Real)> = bodies
        .iter()
        .map(|b| b.acceleration(dt, t, gravity))
        .collect();
    for b in bodies.iter_mut() {
        b.force = Vector::ZERO;
        b.moment = 0.0;
        b.wall_pressure.iter_mut().for_each(|w| *w = 0.0);
    }
    // Serial, in particle order: a fixed summation order whatever the thread count.
    for i in 0..p.len() {
        let k = p.body[i];
        if k == crate::particles::NO_BODY || p.kind[i] != Kind::Wall || p.p[i] == 0.0 {
            continue;
        }
        let b = &mut bodies[k as usize];
        let e = b.element_of(p.id[i]);
        let el = b.elements[e];
        let s = b.to_world(el.surface);
        let shift = s - p.pos[i];
        let pressure = if shift == Vector::ZERO {
            p.p[i]
        } else {
            let (a_g, alpha) = accelerations[k as usize];
            let r = s - b.x;
            let a_wall = a_g + alpha * r.perp() - (b.omega * b.omega) * r;
            (p.p[i] + density * (gravity - a_wall).dot(shift)).max(0.0)
        };
        b.wall_pressure[e] = pressure;
        let f = (-pressure * el.ds) * el.normal.rotated(b.theta);
        b.force += f;
        b.moment += (s - b.x).cross(f);
    }
}

/// Puts fluid particles that ended a step inside a body back outside it: each is moved to
/// `gap` outside the nearest side, along that side's outward normal, and loses the part of its
/// velocity, relative to the body, that points into it. Returns how many were moved.
///
/// The body's wall layer and the collision model keep fluid out in all but the most violent
/// moments (a jet at two to five times the body's speed meeting the keel's corner may cross
/// the single wall layer in one step); a particle left among the dummy particles would carry an
/// unbounded pressure, so this last guard is geometric, like the tank's.
pub fn keep_outside_bodies(bodies: &[RigidBody], p: &mut Particles, gap: Real) -> usize {
    let mut moved = 0;
    for b in bodies {
        let poly = b.world_outline();
        let n = poly.len();
        let signed: Real = (0..n).map(|k| poly[k].cross(poly[(k + 1) % n])).sum();
        let (lo, hi) = poly.iter().fold(
            (
                Vector::new(Real::MAX, Real::MAX),
                Vector::new(Real::MIN, Real::MIN),
            ),
            |(lo, hi), q| {
                (
                    Vector::new(lo.x.min(q.x), lo.y.min(q.y)),
                    Vector::new(hi.x.max(q.x), hi.y.max(q.y)),
                )
            },
        );
        // Each particle on its own, in parallel (the count is exact in any order).
        moved += p
            .pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.kind.par_iter())
            .with_min_len(crate::parallel::PARTICLES_PER_TASK)
            .map(|((pos, vel), kind)| {
                let x = *pos;
                if *kind != Kind::Fluid
                    || x.x < lo.x
                    || x.x > hi.x
                    || x.y < lo.y
                    || x.y > hi.y
                    || !inside(&poly, x)
                {
                    return 0;
                }
                let (foot, k) = nearest_on_outline(&poly, x);
                let t = poly[(k + 1) % n] - poly[k];
                let normal = (signed.signum() / t.norm()) * Vector::new(t.y, -t.x);
                *pos = foot + gap * normal;
                let rel = *vel - b.velocity_at(b.to_local(*pos));
                let vn = rel.dot(normal);
                if vn < 0.0 {
                    *vel -= vn * normal;
                }
                1
            })
            .sum::<usize>();
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::rigid::tests::falling_wedge;
    use crate::io::case::Dof;

    #[test]
    fn the_gap_to_the_fluid_is_measured_to_the_bodys_box() {
        let b = falling_wedge();
        let keel = b.keel_world();
        let mut p = Particles::default();
        // Below the keel, beside the chine and inside the box's x range.
        p.push(
            Vector::new(keel.x, keel.y - 0.3),
            Kind::Fluid,
            crate::particles::NO_BODY,
        );
        p.push(
            Vector::new(keel.x + 0.1, keel.y - 0.2),
            Kind::Fluid,
            crate::particles::NO_BODY,
        );
        let chine = b.to_world(b.outline[1]);
        p.push(
            Vector::new(chine.x + 0.15, chine.y),
            Kind::Fluid,
            crate::particles::NO_BODY,
        );
        // A wall particle nearer than all of them does not count.
        p.push(
            Vector::new(keel.x, keel.y - 0.01),
            Kind::Wall,
            crate::particles::NO_BODY,
        );
        let gap = gaps_to_fluid(std::slice::from_ref(&b), &p);
        assert!((gap[0] - 0.15).abs() < 1e-12, "{gap:?}");
        // The corner of the box: the diagonal distance.
        p.push(
            Vector::new(chine.x + 0.03, keel.y - 0.04),
            Kind::Fluid,
            crate::particles::NO_BODY,
        );
        let gap = gaps_to_fluid(std::slice::from_ref(&b), &p);
        assert!((gap[0] - 0.05).abs() < 1e-12, "{gap:?}");
        assert_eq!(
            gaps_to_fluid(&[b], &Particles::default()),
            vec![Real::INFINITY]
        );
    }

    /// A wedge under water, its wall layer half a spacing inside the outline and tilted, held
    /// (prescribed at rest) and free (accelerating): with each wall particle at the pressure of
    /// the field ρ(g − a)·r + P₀ at its place, the force on the outline is the field's,
    /// −ρ(g − a) A, and its moment about the centre of gravity (r_C − r_G) × that force: the
    /// field is continued from the wall layer to the outline exactly.
    #[test]
    fn the_wall_layers_pressure_continued_to_the_outline_gives_the_outlines_load() {
        use super::super::geometry::polygon_properties;
        use super::super::rigid::Motion;
        let (rho, g, l0) = (1000.0, Vector::new(0.0, -9.8), 0.005);
        for (motion, a) in [
            (Motion::Prescribed(vec![(0.0, 0.0, 0.0)]), Vector::ZERO),
            (Motion::Free(vec![Dof::X, Dof::Y]), Vector::new(0.5, 3.0)),
        ] {
            let mut b = falling_wedge();
            b.theta = 0.3;
            b.motion = motion;
            // The last step's force, which sets a free body's acceleration a = g + F/M.
            b.force = b.mass * (a - g);
            let mut p = Particles::default();
            b.add_particles(&mut p, 0, l0, 2, 0.5 * l0);
            let field = |x: Vector| 1.0e5 + rho * (g - a).dot(x);
            for i in 0..p.len() {
                p.p[i] = field(p.pos[i]);
            }
            let mut bodies = vec![b];
            pressure_forces(&mut bodies, &p, rho, g, 1e-4, 0.0);
            let b = &bodies[0];
            let (area, centroid, _) = polygon_properties(&b.outline);
            let f = (-rho * area) * (g - a);
            let arm = (centroid - b.cog_local).rotated(b.theta);
            assert!(
                (b.force - f).norm() < 1e-9 * f.norm(),
                "{:?} vs {f:?}",
                b.force
            );
            // The moment's integrand is quadratic along an edge, which the trapezoidal rule
            // integrates to O(Δs²): within a thousandth of |F|·l0.
            assert!(
                (b.moment - arm.cross(f)).abs() < 1e-3 * f.norm() * l0,
                "{} vs {}",
                b.moment,
                arm.cross(f)
            );
            // The outline's pressure is the field's there, and the wall particles lie inside.
            for (e, &w) in b.elements.iter().zip(&b.wall_pressure) {
                assert!((w - field(b.to_world(e.surface))).abs() < 1e-6);
            }
        }
    }
}
