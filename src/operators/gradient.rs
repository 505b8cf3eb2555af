//! The pressure gradient, eq. (3), and the local-minimum form that the correction uses.

use super::per_particle;
use crate::kernel::Reference;
use crate::math::{Real, Vector};
use crate::neighbors::{Neighbors, Pairs};
use crate::particles::Kind;

/// The pressure a dummy neighbour at offset `d` = r_j − r_i takes for particle i: the
/// particle's own pressure continued by the hydrostatic gradient `head` = ρ g, and not below
/// zero, the pressure of the air above the free surface (see the module notes of
/// [`crate::operators`]).
#[inline]
pub fn dummy_pressure(pi: Real, head: Vector, d: Vector) -> Real {
    (pi + head.dot(d)).max(0.0)
}

/// Pairs closer than this many l0 use this distance in the 1/|r_ij|² of the gradient.
///
/// The paper is silent here. Two particles that come much closer than l0 (a surge hitting a
/// wall, a jet meeting the body) make 1/|r_ij|² blow up, and one step later the pair is kicked
/// apart at hundreds of m/s (the dam break and the wedge at fine resolutions both stopped that
/// way). Below 0.5 l0, the collision distance, the collision model is what separates such
/// pairs; the gradient's pair force is capped at its value at 0.5 l0. Pairs at the lattice
/// distance (l0 and more) are untouched.
pub const GRADIENT_MIN_DISTANCE: Real = 0.5;

/// The local minimum P̂_i = min(φ_i, min_j φ_j) over particle `i` and its non-dummy neighbours
/// in `pairs`.
#[inline]
pub fn local_minimum_at(pairs: Pairs, phi: &[Real], kind: &[Kind], i: usize) -> Real {
    let mut m = phi[i];
    for &j in pairs.j {
        let j = j as usize;
        if kind[j] != Kind::Dummy {
            m = m.min(phi[j]);
        }
    }
    m
}

/// [`local_minimum_at`] of every particle.
pub fn local_minimum(nb: &Neighbors, phi: &[Real], kind: &[Kind]) -> Vec<Real> {
    per_particle(phi.len(), |i| local_minimum_at(nb.of(i), phi, kind, i))
}

/// The per-particle offset P̂_i of [`gradient_at`].
#[derive(Clone, Copy, Debug)]
pub enum Offset<'a> {
    /// P̂_i = 0: eq. (3) itself.
    Zero,
    /// P̂_i given for every particle.
    Given(&'a [Real]),
    /// P̂_i the [`local_minimum_at`] over the non-dummy particles of these kinds, formed for each
    /// particle just before its sum: its pairs are read for the minimum and then again, still
    /// in cache, for the sum (the same numbers as [`local_minimum`] followed by
    /// [`Offset::Given`], without a separate pass over all pairs).
    LocalMinimum(&'a [Kind]),
}

/// Eq. (3) at particle `i` with `pairs`, with an offset P̂_i subtracted from both pressures of each pair:
///
/// ⟨∇φ⟩_i = (D/n⁰) Σ_{j≠i} (φ_j + φ_i − 2 P̂_i)/max(|r_j − r_i|, r_min)² · (r_j − r_i) W(|r_j − r_i|),
///
/// with r_min = [`GRADIENT_MIN_DISTANCE`]·l0, summed in list order. With [`Offset::Zero`] this
/// is the momentum-conservative gradient of eq. (3). With `dummies = (kind, ρg)` given, a dummy
/// neighbour takes φ_j := [`dummy_pressure`].
///
/// On a regular lattice with full support eq. (3) is exact for linear fields. On an irregular
/// arrangement the term 2φ_i Σ_j r_ij W/|r_ij|² no longer cancels: for the pressure it acts as a
/// repulsion from crowded neighbours, which keeps the particle distribution regular, and it is
/// what makes the pair forces equal and opposite (momentum conservation). With P̂_i the local
/// minimum ([`local_minimum_at`]) the gradient of a linear field on a full lattice is unchanged,
/// but the repulsion term 2(φ_i − P̂_i) Σ r_ij W/|r_ij|² scales with the local pressure
/// *difference* instead of the pressure itself (see `step` for why that matters).
#[inline]
pub fn gradient_at(
    pairs: Pairs,
    r: &Reference,
    pos: &[Vector],
    phi: &[Real],
    dummies: Option<(&[Kind], Vector)>,
    offset: Offset,
    i: usize,
) -> Vector {
    let floor2 = (GRADIENT_MIN_DISTANCE * r.l0).powi(2);
    let mut g = Vector::ZERO;
    let base = phi[i]
        - match offset {
            Offset::Zero => 0.0,
            Offset::Given(o) => 2.0 * o[i],
            Offset::LocalMinimum(kind) => 2.0 * local_minimum_at(pairs, phi, kind, i),
        };
    for (k, &w) in pairs.w.iter().enumerate() {
        let j = pairs.j[k] as usize;
        let d = pairs.d(pos, i, k);
        let pj = match dummies {
            Some((kind, head)) if kind[j] == Kind::Dummy => dummy_pressure(phi[i], head, d),
            _ => phi[j],
        };
        g += ((pj + base) * w / d.norm2().max(floor2)) * d;
    }
    r.grad_coef() * g
}

/// Pairs spanning less than this fraction of the full lattice's moment determinant leave the
/// corrected gradient uncorrected.
///
/// The correction inverts the moment matrix of the pairs, which is singular where they lie
/// nearly on a line (a particle of a one-particle sheet or a lone droplet). A tenth of the full
/// lattice's determinant (n⁰/D)² keeps every particle of a flat surface, a wall corner and a
/// jet two particles thick corrected, and falls back only where the inverse would amplify the
/// pressure differences tenfold or more.
pub const CORRECTION_MIN_DETERMINANT: Real = 0.1;

/// The first-order corrected gradient at particle `i` (`pressure.gradient = "corrected"`; not in
/// the paper): the pressure differences of eq. (3), with the moment matrix of the pairs inverted,
///
/// ⟨∇φ⟩_i = M_i⁻¹ Σ_{j≠i} (φ_j − φ_i) r_ij w_ij / |r_ij|²,  M_i = Σ_{j≠i} w_ij r_ij ⊗ r_ij / |r_ij|²,
///
/// r_ij = r_j − r_i, |r_ij| not below [`GRADIENT_MIN_DISTANCE`]·l0 in both sums (which keeps
/// it exact). It is exact for a linear field on any arrangement whose pairs span the plane,
/// truncated supports (a free surface, a wall corner) included, and a uniform pressure exerts
/// no force: there is no repulsion term, and so none of the negative shear stiffness that the
/// repulsion of eq. (3) gives a square lattice ([`gradient_at`]). Nor does anything keep the
/// arrangement regular; [`crate::shifting`] does that. This is the corrected gradient of
/// Randles & Libersky (1996) and Bonet & Lok (1999) in MPS form, used by Khayyer & Gotoh
/// (2011). With fewer pairs than [`CORRECTION_MIN_DETERMINANT`] allows, it is the uncorrected
/// difference form (D/n⁰) Σ (φ_j − φ_i) r_ij w_ij/|r_ij|². Dummy neighbours take
/// [`dummy_pressure`], as in [`gradient_at`].
#[inline]
pub fn corrected_gradient_at(
    pairs: Pairs,
    r: &Reference,
    pos: &[Vector],
    phi: &[Real],
    dummies: Option<(&[Kind], Vector)>,
    i: usize,
) -> Vector {
    let floor2 = (GRADIENT_MIN_DISTANCE * r.l0).powi(2);
    let (mut g, mut mxx, mut mxy, mut myy) = (Vector::ZERO, 0.0, 0.0, 0.0);
    for (k, &w) in pairs.w.iter().enumerate() {
        let j = pairs.j[k] as usize;
        let d = pairs.d(pos, i, k);
        let pj = match dummies {
            Some((kind, head)) if kind[j] == Kind::Dummy => dummy_pressure(phi[i], head, d),
            _ => phi[j],
        };
        let q = w / d.norm2().max(floor2);
        g += ((pj - phi[i]) * q) * d;
        mxx += q * d.x * d.x;
        mxy += q * d.x * d.y;
        myy += q * d.y * d.y;
    }
    let det = mxx * myy - mxy * mxy;
    let full = 1.0 / (r.grad_coef() * r.grad_coef());
    if det > CORRECTION_MIN_DETERMINANT * full {
        Vector::new((myy * g.x - mxy * g.y) / det, (mxx * g.y - mxy * g.x) / det)
    } else {
        r.grad_coef() * g
    }
}

/// [`corrected_gradient_at`] of every particle.
pub fn corrected_gradient(
    nb: &Neighbors,
    r: &Reference,
    pos: &[Vector],
    phi: &[Real],
    dummies: Option<(&[Kind], Vector)>,
) -> Vec<Vector> {
    per_particle(phi.len(), |i| {
        corrected_gradient_at(nb.of(i), r, pos, phi, dummies, i)
    })
}

/// [`gradient_at`] of every particle, with the offset `offset`.
pub fn gradient_offset(
    nb: &Neighbors,
    r: &Reference,
    pos: &[Vector],
    phi: &[Real],
    dummies: Option<(&[Kind], Vector)>,
    offset: Offset,
) -> Vec<Vector> {
    per_particle(phi.len(), |i| {
        gradient_at(nb.of(i), r, pos, phi, dummies, offset, i)
    })
}

/// Eq. (3) itself ([`gradient_offset`] with [`Offset::Zero`]) at every particle.
pub fn gradient(
    nb: &Neighbors,
    r: &Reference,
    pos: &[Vector],
    phi: &[Real],
    dummies: Option<(&[Kind], Vector)>,
) -> Vec<Vector> {
    gradient_offset(nb, r, pos, phi, dummies, Offset::Zero)
}

#[cfg(test)]
mod tests {
    use super::super::fixtures::{fixture, interior};
    use super::*;

    #[test]
    fn gradient_of_a_linear_field_is_exact_on_a_lattice() {
        // φ = 3x − 2y + 5: ∇φ = (3, −2), with and without the local minimum subtracted.
        let n = 20;
        let (p, r, nb, l0) = fixture(n, 0.0);
        let phi: Vec<Real> = p.pos.iter().map(|q| 3.0 * q.x - 2.0 * q.y + 5.0).collect();
        let g = gradient(&nb, &r, &p.pos, &phi, None);
        let gm = gradient_offset(&nb, &r, &p.pos, &phi, None, Offset::LocalMinimum(&p.kind));
        for &i in &interior(&p, n, l0, 3.0) {
            assert!((g[i] - Vector::new(3.0, -2.0)).norm() < 1e-9, "{:?}", g[i]);
            assert!(
                (gm[i] - Vector::new(3.0, -2.0)).norm() < 1e-9,
                "{:?}",
                gm[i]
            );
        }
    }

    #[test]
    fn corrected_gradient_is_exact_for_a_linear_field_on_a_jittered_lattice_and_at_its_edges() {
        // φ = 3x − 2y + 5 on a lattice jittered by ±10 % of l0: every particle whose pairs span
        // the plane, edges and corners included, has ∇φ = (3, −2); eq. (3)'s is off.
        let n = 20;
        let (p, r, nb, _) = fixture(n, 0.2);
        let phi: Vec<Real> = p.pos.iter().map(|q| 3.0 * q.x - 2.0 * q.y + 5.0).collect();
        let g = corrected_gradient(&nb, &r, &p.pos, &phi, None);
        let plain = gradient(&nb, &r, &p.pos, &phi, None);
        let exact = Vector::new(3.0, -2.0);
        for (i, gi) in g.iter().enumerate() {
            assert!((*gi - exact).norm() < 1e-9, "{i}: {gi:?}");
        }
        let worst = plain
            .iter()
            .map(|gi| (*gi - exact).norm())
            .fold(0.0, Real::max);
        assert!(worst > 1.0, "eq. (3) at the edge: {worst}");
        // A uniform pressure exerts no force.
        let uniform = vec![7.0e3; p.len()];
        let g = corrected_gradient(&nb, &r, &p.pos, &uniform, None);
        assert!(g.iter().all(|gi| gi.norm() == 0.0));
    }

    #[test]
    fn corrected_gradient_falls_back_on_a_line_of_particles() {
        // Particles on a line: the moment matrix is singular; the difference form is used.
        let l0 = 0.01;
        let r = Reference::new(l0, 2.1 * l0, 2.1 * l0);
        let mut p = crate::particles::Particles::default();
        for a in 0..5 {
            p.push(
                Vector::new(a as Real * l0, 0.0),
                Kind::Fluid,
                crate::particles::NO_BODY,
            );
        }
        let nb = crate::neighbors::build(&p, &r).unwrap();
        let phi: Vec<Real> = p.pos.iter().map(|q| 2.0 * q.x).collect();
        let g = corrected_gradient(&nb, &r, &p.pos, &phi, None);
        assert!(g.iter().all(|gi| gi.x.is_finite() && gi.y == 0.0));
        assert!(g[2].x > 0.0);
    }

    #[test]
    fn local_minimum_formed_in_the_gradient_pass_equals_the_separate_one() {
        let (mut p, r, nb, _) = fixture(25, 0.2);
        // A few dummies, which the minimum skips and the gradient continues hydrostatically.
        for i in (0..p.len()).step_by(7) {
            p.kind[i] = Kind::Dummy;
        }
        let phi: Vec<Real> = p
            .pos
            .iter()
            .map(|q| 1e3 * (q.x * 40.0).sin() + 5e2 * q.y)
            .collect();
        let head = Vector::new(0.0, -9810.0);
        let dummies = Some((&p.kind[..], head));
        let off = local_minimum(&nb, &phi, &p.kind);
        let given = gradient_offset(&nb, &r, &p.pos, &phi, dummies, Offset::Given(&off));
        let inline = gradient_offset(
            &nb,
            &r,
            &p.pos,
            &phi,
            dummies,
            Offset::LocalMinimum(&p.kind),
        );
        let zero = gradient_offset(&nb, &r, &p.pos, &phi, dummies, Offset::Zero);
        for i in 0..p.len() {
            assert_eq!(given[i].x.to_bits(), inline[i].x.to_bits(), "x at {i}");
            assert_eq!(given[i].y.to_bits(), inline[i].y.to_bits(), "y at {i}");
        }
        assert!((0..p.len()).any(|i| (zero[i] - inline[i]).norm() > 1.0));
    }
}
