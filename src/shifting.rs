//! Particle shifting (not in the paper): interior fluid particles are moved a little away from
//! the side where their neighbours crowd, after the pressure correction.
//!
//! δr_i = ε l0 ⟨F⟩_i / |F|⁰,
//!
//! with ⟨F⟩_i the asymmetry of eq. (10) at r* (it points away from the crowded side and vanishes
//! with full, symmetric support) and |F|⁰ its value at a flat free surface, so a particle moves
//! at most about ε l0 per step. This is the concentration-gradient shift of Xu et al. (2009) and
//! Lind et al. (2012), δr ∝ −∇C, with the number-density asymmetry standing in for −∇C.
//!
//! Interior fluid particles, neither free-surface particles nor neighbours of one, move by that
//! shift. At the surface the asymmetry is the surface's normal, not disorder, and a shift along
//! it would move the surface itself; there a particle moves along the surface only, by
//! ε l0 (I − n̂ ⊗ n̂) ⟨G⟩_i / |G|⁰, with n̂ = ⟨F⟩_i/|⟨F⟩_i| and ⟨G⟩ the asymmetry of the nearest
//! shell alone ([`near_asymmetry_at`]), which sees a pair crowding along the surface that the
//! wider sum of eq. (10) averages away. This is the surface treatment of Lind et al. (2012) and
//! of the optimized shifting of Khayyer, Gotoh & Shimizu (2017). It matters with the corrected
//! gradient ([`crate::operators::corrected_gradient_at`]), which has no repulsion: without it,
//! still water 1 m deep at l0 = 0.01 m (`hydrostatic`) gathers its surface particles into
//! clusters at 1.6 n⁰ next to the side walls, flagged surface with P = 0 and so never pushed
//! apart, and blows up at 1.85 s; with it the same water runs its 2 s.
//! Velocities are not interpolated to the new positions: the shift is a fraction of a per cent
//! of the flow's own displacement per step.
//!
//! The projection of eq. (9) corrects the divergence of the velocity, not the arrangement of the
//! particles, and an irregular arrangement makes the operators' errors, and so the pressure,
//! differ from step to step; a regular one keeps them steady.

use crate::kernel::Reference;
use crate::math::{Real, Vector};
use crate::neighbors::{Neighbors, Pairs};
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// The shift δr_i of particle `i` with `pairs` and the positions `pos` at r*, from its
/// asymmetry `f` (eq. 10) there; zero for particles that are not fluid particles. Interior
/// particles move by ε l0 ⟨F⟩/|F|⁰; a surface particle or a neighbour of one moves along the
/// surface only, by ε l0 (I − n̂ ⊗ n̂)⟨G⟩/|G|⁰ (see the module notes).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn shift_at(
    pairs: Pairs,
    r: &Reference,
    eps: Real,
    f: Vector,
    pos: &[Vector],
    kind: &[Kind],
    surface: &[bool],
    i: usize,
) -> Vector {
    if kind[i] != Kind::Fluid {
        return Vector::ZERO;
    }
    if !surface[i] && !pairs.j.iter().any(|&j| surface[j as usize]) {
        return (eps * r.l0 / r.f0) * f;
    }
    let fn_ = f.norm();
    if fn_ == 0.0 {
        return Vector::ZERO;
    }
    let n = (1.0 / fn_) * f;
    let g = near_asymmetry_at(pairs, r, pos, i);
    let t = g - g.dot(n) * n;
    (eps * r.l0 / NEAR_G0) * t
}

/// Radius of the nearest shell, in l0: the four nearest neighbours of the lattice and the four
/// diagonal ones (√2 l0), not the second shell (2 l0).
pub const NEAR_RADIUS: Real = 1.5;

/// |G|⁰: |⟨G⟩| of a particle on the flat surface of a half-filled lattice, its neighbour below
/// (weight 1/2) and the two diagonal ones below (weight 1.5/√2 − 1, at 45°).
const NEAR_G0: Real =
    0.5 + 2.0 * std::f64::consts::FRAC_1_SQRT_2 * (NEAR_RADIUS / std::f64::consts::SQRT_2 - 1.0);

/// ⟨G⟩_i = Σ_{|r_ij| < 1.5 l0} (r_i − r_j)/|r_ij| · (1.5 l0/|r_ij| − 1): the asymmetry of the
/// nearest shell only, pointing away from the closest neighbours.
#[inline]
pub fn near_asymmetry_at(pairs: Pairs, r: &Reference, pos: &[Vector], i: usize) -> Vector {
    let rs = NEAR_RADIUS * r.l0;
    let mut g = Vector::ZERO;
    for k in 0..pairs.j.len() {
        let d = pairs.d(pos, i, k);
        let dist = d.norm();
        if dist < rs && dist > 0.0 {
            g += (-(rs / dist - 1.0) / dist) * d;
        }
    }
    g
}

/// Shifts every fluid particle of `p` by [`shift_at`], with the lists `nb`, the positions
/// `pos_star` and the asymmetry `f` found at r*, in place.
pub fn apply(
    p: &mut Particles,
    nb: &Neighbors,
    r: &Reference,
    eps: Real,
    f: &[Vector],
    pos_star: &[Vector],
) {
    let Particles {
        pos, kind, surface, ..
    } = p;
    pos.par_iter_mut()
        .enumerate()
        .with_min_len(1024)
        .for_each(|(i, x)| *x += shift_at(nb.of(i), r, eps, f[i], pos_star, kind, surface, i));
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::NO_BODY;

    #[test]
    fn a_crowded_particle_moves_away_from_its_crowd_and_a_regular_one_stays() {
        let l0 = 0.01;
        let r = Reference::new(l0, 2.1 * l0, 2.1 * l0);
        let mut p = Particles::default();
        for a in -4..=4 {
            for b in -4..=4 {
                p.push(
                    Vector::new(a as Real * l0, b as Real * l0),
                    Kind::Fluid,
                    NO_BODY,
                );
            }
        }
        let centre = p.pos.iter().position(|q| q.norm() < 1e-12).unwrap();
        p.surface = vec![false; p.len()];
        let nb = crate::neighbors::build(&p, &r).unwrap();
        let f = crate::operators::asymmetry(&nb, &r, &p.pos);
        let s = shift_at(
            nb.of(centre),
            &r,
            0.02,
            f[centre],
            &p.pos,
            &p.kind,
            &p.surface,
            centre,
        );
        assert!(s.norm() < 1e-12, "{s:?}");
        // Move the centre particle toward +x: it is pushed back toward −x.
        p.pos[centre].x += 0.3 * l0;
        let nb = crate::neighbors::build(&p, &r).unwrap();
        let f = crate::operators::asymmetry(&nb, &r, &p.pos);
        let i = (0..p.len())
            .find(|&i| (p.pos[i] - Vector::new(0.3 * l0, 0.0)).norm() < 1e-12)
            .unwrap();
        let s = shift_at(nb.of(i), &r, 0.02, f[i], &p.pos, &p.kind, &p.surface, i);
        assert!(
            s.x < 0.0 && s.x.abs() < 0.02 * l0 && s.y.abs() < 1e-9 * l0,
            "{s:?}"
        );
        // Next to the surface, a particle moves along it only: the same displacement toward
        // +x, with the surface normal along y, gives no shift across.
        let j = nb.of(i).j[0] as usize;
        p.surface[j] = true;
        let up = Vector::new(0.0, r.f0);
        let s = shift_at(nb.of(i), &r, 0.02, up, &p.pos, &p.kind, &p.surface, i);
        assert!(s.x < 0.0 && s.y.abs() < 1e-12 * l0, "{s:?}");
        // Normal to the crowding, nothing moves.
        let side = Vector::new(r.f0, 0.0);
        let s = shift_at(nb.of(i), &r, 0.02, side, &p.pos, &p.kind, &p.surface, i);
        assert!(s.norm() < 1e-12 * l0, "{s:?}");
    }
}
