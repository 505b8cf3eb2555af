//! Tank walls: one wall layer next to the fluid and dummy layers behind it.
//!
//! The fluid lattice has particles at ((i + ½) l0, (j + ½) l0). The wall layer sits half a
//! spacing outside the inner faces (x = −½ l0, x = W + ½ l0, y = −½ l0) so that it continues the
//! fluid lattice, and dummy layers follow at every l0 further out. The number of dummy layers is
//! the largest k with k·l0 < r_max: then every wall particle has full support and its number
//! density is n⁰ when the fluid beside it is at rest.

use crate::math::{Real, Vector};
use crate::particles::{Kind, NO_BODY, Particles};
use rayon::prelude::*;

/// Number of dummy layers behind the wall layer for a kernel radius `rmax`.
pub fn dummy_layers(l0: Real, rmax: Real) -> usize {
    ((rmax / l0) - 1e-9).floor() as usize
}

/// Adds the walls of an open tank of inner width `width` and wall height `height`.
pub fn add_tank(p: &mut Particles, l0: Real, rmax: Real, width: Real, height: Real) {
    let layers = dummy_layers(l0, rmax);
    let nx = (width / l0).round() as i64;
    let ny = (height / l0).round() as i64;
    for k in 0..=layers as i64 {
        let kind = if k == 0 { Kind::Wall } else { Kind::Dummy };
        // Floor row of this layer, corners included.
        for i in -1 - k..=nx + k {
            p.push(
                Vector::new((i as Real + 0.5) * l0, -(k as Real + 0.5) * l0),
                kind,
                NO_BODY,
            );
        }
        // Side columns of this layer, above the floor row.
        for j in -k..ny {
            let y = (j as Real + 0.5) * l0;
            p.push(Vector::new(-(k as Real + 0.5) * l0, y), kind, NO_BODY);
            p.push(
                Vector::new(width + (k as Real + 0.5) * l0, y),
                kind,
                NO_BODY,
            );
        }
    }
}

/// Adds fluid particles on the lattice ((i + ½) l0, (j + ½) l0) inside [x0, x1) × [y0, y1),
/// skipping those for which `blocked` is true (e.g. inside a body).
pub fn add_block(
    p: &mut Particles,
    l0: Real,
    x: [Real; 2],
    y: [Real; 2],
    blocked: impl Fn(Vector) -> bool,
) {
    let eps = 1e-9 * l0;
    let i0 = ((x[0] / l0) - 0.5 - eps).ceil() as i64;
    let i1 = ((x[1] / l0) - 0.5 - eps).ceil() as i64;
    let j0 = ((y[0] / l0) - 0.5 - eps).ceil() as i64;
    let j1 = ((y[1] / l0) - 0.5 - eps).ceil() as i64;
    for i in i0..i1 {
        for j in j0..j1 {
            let q = Vector::new((i as Real + 0.5) * l0, (j as Real + 0.5) * l0);
            if !blocked(q) {
                p.push(q, Kind::Fluid, NO_BODY);
            }
        }
    }
}

/// Keeps fluid particles inside the tank: a fluid particle found beyond an inner wall face
/// (x < 0 or x > width below the wall top, or y < 0) is reflected back across the face and
/// loses the velocity component that carried it out. (Reflection rather than projection onto
/// the face, so that two particles past a corner never land on the same point.) Returns how many particles were corrected.
///
/// The paper is silent on wall penetration. The wall layer repels fluid through its pressure
/// and the collision model, but a surge that hits a wall can be flagged free surface there
/// (P = 0) and thin, fast sheets can cross the wall layer within one step; once among the
/// dummy particles a fluid particle is crushed and kicked out of the domain. The inner faces
/// of a tank are known exactly, so this last guard is geometric. Fluid resting against a wall
/// sits l0/2 from the face and is never touched.
pub fn keep_inside_tank(p: &mut Particles, width: Real, height: Real) -> usize {
    // Each particle on its own, in parallel (the count is exact in any order).
    p.pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.kind.par_iter())
        .with_min_len(crate::parallel::PARTICLES_PER_TASK)
        .map(|((x, u), k)| {
            if *k != Kind::Fluid {
                return 0;
            }
            let mut hit = false;
            if x.y < 0.0 {
                x.y = -x.y;
                u.y = u.y.max(0.0);
                hit = true;
            }
            if x.y <= height {
                if x.x < 0.0 {
                    x.x = -x.x;
                    u.x = u.x.max(0.0);
                    hit = true;
                } else if x.x > width {
                    x.x = 2.0 * width - x.x;
                    u.x = u.x.min(0.0);
                    hit = true;
                }
            }
            hit as usize
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_and_tank_counts() {
        let mut p = Particles::default();
        add_block(&mut p, 0.01, [0.0, 0.1], [0.0, 0.2], |_| false);
        assert_eq!(p.count(Kind::Fluid), 200);
        add_tank(&mut p, 0.01, 0.021, 0.1, 0.2);
        assert_eq!(dummy_layers(0.01, 0.021), 2);
        // Wall layer: floor 12 + two sides of 20.
        assert_eq!(p.count(Kind::Wall), 12 + 40);
        // No two particles coincide.
        for a in 0..p.len() {
            for b in 0..a {
                assert!((p.pos[a] - p.pos[b]).norm() > 0.5 * 0.01);
            }
        }
    }
}
