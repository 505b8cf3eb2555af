//! The paper's particle interaction models, each a small unit summing over the neighbours of
//! one particle, with a parallel loop over all particles around it.
//!
//! | equation | unit (one particle) | all particles |
//! | --- | --- | --- |
//! | (3) gradient | [`gradient_at`] | [`gradient`], [`gradient_offset`] |
//! | corrected gradient (not in the paper) | [`corrected_gradient_at`] | [`corrected_gradient`] |
//! | (5) number density | [`number_density_at`] | [`number_density`] |
//! | (6) divergence | [`divergence_at`] | [`divergence`] |
//! | (7) Laplacian | [`laplacian_at`], [`laplacian_vector_at`] | [`laplacian`], [`laplacian_vector`] |
//! | (10) asymmetry | [`asymmetry_at`] | [`asymmetry`] |
//!
//! The time step calls the units of eqs. (5), (10) and (6) for each particle as the neighbour
//! search at r* finds its pairs (`neighbors::build_into_visiting`), while they are in cache;
//! the whole-field functions give the same bits from the finished lists.
//!
//! All operators read the pair weights W of [`Neighbors`] and recompute the offset
//! r_ij = r_j − r_i from the positions they are given, which must be the positions the list was
//! built at. Rows of dummy particles are empty and their results zero.
//!
//! **Dummy particles carry no pressure of their own.** In the pressure gradient and in the
//! pressure Laplacian a dummy neighbour j of particle i takes the pressure of i continued by the
//! hydrostatic gradient, P_j := max(P_i + ρ g·(r_j − r_i), 0) ([`dummy_pressure`]): the wall
//! condition ∂P/∂n = ρ g·n of water at rest against a wall, and zero where that continuation
//! reaches above the free surface (a dummy beside a surface particle is in air; a negative
//! pressure there pulled surface particles into the wall). The PPE chooses between the two
//! branches with the previous step's P_i, to stay linear in the unknowns (`pressure`); the
//! gradient applies the rule to the new pressure, so where a near-surface particle's pressure
//! crosses ρ g·(r_i − r_j) within a step the two use different dummy pressures for it. The paper
//! is silent on dummy pressures. The plain mirror P_j := P_i (a zero normal gradient) that many
//! MPS codes use is wrong by ρ g l0 per dummy layer under gravity: it biases wall pressures
//! toward the fluid beside them and the buoyancy of a submerged body, and a hydrostatic field's
//! gradient next to a floor comes out off by a few per cent, where this rule makes it exact
//! (unit test in `pressure`; the measurements are in docs/method.md). The acceleration of a
//! moving wall is left out of the condition: its share ρ a l0 is small against the impact
//! pressures it would correct. The rule needs no wall-to-dummy mapping, works unchanged for
//! moving bodies, and keeps the pairwise form of eq. (3).

use rayon::prelude::*;

mod asymmetry;
mod divergence;
#[cfg(test)]
mod fixtures;
mod gradient;
mod laplacian;
mod number_density;

pub use asymmetry::{asymmetry, asymmetry_at};
pub use divergence::{divergence, divergence_at};
pub use gradient::{
    CORRECTION_MIN_DETERMINANT, GRADIENT_MIN_DISTANCE, Offset, corrected_gradient,
    corrected_gradient_at, dummy_pressure, gradient, gradient_at, gradient_offset, local_minimum,
    local_minimum_at,
};
pub use laplacian::{laplacian, laplacian_at, laplacian_vector, laplacian_vector_at};
pub use number_density::{number_density, number_density_at};

/// Particles per rayon task in the operator loops.
const CHUNK: usize = 1024;

/// Runs `f(i)` for every particle in parallel and collects the results in particle order.
fn per_particle<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    (0..n).into_par_iter().with_min_len(CHUNK).map(f).collect()
}

#[cfg(test)]
mod tests {
    use super::fixtures::fixture;
    use super::*;
    use crate::kernel::Reference;
    use crate::math::{Real, Vector};
    use crate::neighbors::{self, Neighbors};
    use crate::particles::{Kind, NO_BODY, Particles};

    /// Eqs. (5), (10) and (6) as the step forms them: the units called as the build finds each
    /// particle's pairs, into arrays of the particles' length.
    fn summed_in_the_build(
        p: &Particles,
        r: &Reference,
        phi: &[Vector],
        nb: &mut Neighbors,
    ) -> (Vec<Real>, Vec<Vector>, Vec<Real>) {
        let n = p.len();
        // Stale values, overwritten.
        let (mut dn, mut df, mut dd) =
            (vec![7.0; n], vec![Vector::new(1.0, 2.0); n], vec![-1.0; n]);
        neighbors::build_into_visiting(
            &p.pos,
            &p.kind,
            r,
            nb,
            (&mut dn[..], &mut df[..], &mut dd[..]),
            |i, pairs| {
                (
                    number_density_at(pairs),
                    asymmetry_at(pairs, r, &p.pos, i),
                    divergence_at(pairs, r, &p.pos, phi, i),
                )
            },
        )
        .unwrap();
        (dn, df, dd)
    }

    #[test]
    fn sums_formed_in_the_build_equal_the_operators_on_the_finished_lists() {
        // A cloud of fluid, wall and dummy particles with random velocities (more than one
        // chunk of particles), with equal and with different radii for the Laplacian, built
        // into fresh and into kept lists.
        let mut p = Particles::default();
        let mut s: u64 = 7;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        for k in 0..3000 {
            let kind = match k % 7 {
                0 => Kind::Dummy,
                1 => Kind::Wall,
                _ => Kind::Fluid,
            };
            let (x, y) = (next(), next());
            p.push(Vector::new(0.3 * x, 0.2 * y), kind, NO_BODY);
            let last = p.len() - 1;
            p.vel[last] = Vector::new(next() - 0.5, next() - 0.5);
        }
        let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let vbits = |v: &[Vector]| {
            v.iter()
                .map(|x| (x.x.to_bits(), x.y.to_bits()))
                .collect::<Vec<_>>()
        };
        let mut kept = Neighbors::default();
        for r in [
            Reference::new(0.01, 0.021, 0.021),
            Reference::new(0.01, 0.021, 0.03),
        ] {
            for nb in [&mut Neighbors::default(), &mut kept] {
                let (n, f, div) = summed_in_the_build(&p, &r, &p.vel, nb);
                let plain = neighbors::build(&p, &r).unwrap();
                for i in 0..p.len() {
                    let (a, b) = (nb.of(i), plain.of(i));
                    assert_eq!((a.j, a.w, a.wl), (b.j, b.w, b.wl), "pairs of {i}");
                }
                assert_eq!(bits(&n), bits(&number_density(nb)));
                assert_eq!(vbits(&f), vbits(&asymmetry(nb, &r, &p.pos)));
                assert_eq!(bits(&div), bits(&divergence(nb, &r, &p.pos, &p.vel)));
                assert!(n.iter().any(|&x| x > 0.0) && div.iter().any(|&x| x != 0.0));
            }
        }
        // On a jittered lattice with a smooth field as well.
        let (p, r, _, _) = fixture(25, 0.2);
        let v: Vec<Vector> = p
            .pos
            .iter()
            .map(|q| Vector::new(q.y.sin(), 3.0 * q.x * q.y))
            .collect();
        let mut nb = Neighbors::default();
        let (n, f, div) = summed_in_the_build(&p, &r, &v, &mut nb);
        assert_eq!(bits(&n), bits(&number_density(&nb)));
        assert_eq!(vbits(&f), vbits(&asymmetry(&nb, &r, &p.pos)));
        assert_eq!(bits(&div), bits(&divergence(&nb, &r, &p.pos, &v)));
    }
}
