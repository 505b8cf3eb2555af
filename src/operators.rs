//! The paper's particle interaction models, each a loop over the neighbours of every particle.
//!
//! All operators read the pair weights W of [`Neighbors`] and recompute the offset
//! r_ij = r_j − r_i from the positions they are given, which must be the positions the list was
//! built at. Rows of dummy particles are empty and
//! their results zero.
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
//! is silent on dummy pressures. The plain mirror P_j := P_i (a zero normal gradient) is what
//! many MPS codes use, but under gravity it is wrong by ρ g l0 per dummy layer: measured, it
//! biased wall pressures toward the fluid beside them (the floor of water at rest −0.22 ρ g l0,
//! against +0.06 with this rule; the buoyancy of a wedge held 10 l0 deep +7.9 % over the first
//! 0.1 s, against +5.1 %; docs/validation.md), and a hydrostatic field's gradient next to a
//! floor comes out 1.7 % off, where this rule makes it exact (unit test in `pressure`). The
//! acceleration of a moving wall is left out of the condition: its share ρ a l0 is below 1 % of
//! the impact pressures it would correct. The rule needs no wall-to-dummy mapping, works
//! unchanged for moving bodies, and keeps the pairwise form of eq. (3).

use crate::kernel::Reference;
use crate::math::{Real, Vector};
use crate::neighbors::Neighbors;
use crate::particles::Kind;
use rayon::prelude::*;

/// Particles per rayon task in the operator loops.
const CHUNK: usize = 1024;

/// Runs `f(i)` for every particle in parallel and collects the results in particle order.
fn per_particle<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    (0..n).into_par_iter().with_min_len(CHUNK).map(f).collect()
}

/// The pressure a dummy neighbour at offset `d` = r_j − r_i takes for particle i: the
/// particle's own pressure continued by the hydrostatic gradient `head` = ρ g, and not below
/// zero, the pressure of the air above the free surface (see the module notes).
#[inline]
pub fn dummy_pressure(pi: Real, head: Vector, d: Vector) -> Real {
    (pi + head.dot(d)).max(0.0)
}

/// Particle number density, eq. (5): ⟨n⟩_i = Σ_{j≠i} W(|r_j − r_i|).
pub fn number_density(nb: &Neighbors) -> Vec<Real> {
    per_particle(nb.offsets.len() - 1, |i| nb.w[nb.range(i)].iter().sum())
}

/// The asymmetry vector of free-surface detection, eq. (10):
/// ⟨F⟩_i = (D/n⁰) Σ_{j≠i} (r_i − r_j)/|r_i − r_j| · W(r_ij). It points out of the fluid.
pub fn asymmetry(nb: &Neighbors, r: &Reference, pos: &[Vector]) -> Vec<Vector> {
    let c = r.grad_coef();
    per_particle(nb.offsets.len() - 1, |i| {
        let mut f = Vector::ZERO;
        for k in nb.range(i) {
            let d = nb.d(pos, i, k);
            f -= (nb.w[k] / d.norm()) * d;
        }
        c * f
    })
}

/// Divergence of a vector field, eq. (6):
/// ⟨∇·Φ⟩_i = (D/n⁰) Σ_{j≠i} (Φ_j − Φ_i)·(r_j − r_i)/|r_j − r_i|² · W(|r_j − r_i|).
pub fn divergence(nb: &Neighbors, r: &Reference, pos: &[Vector], phi: &[Vector]) -> Vec<Real> {
    let c = r.grad_coef();
    per_particle(phi.len(), |i| {
        let mut s = 0.0;
        for k in nb.range(i) {
            let d = nb.d(pos, i, k);
            s += (phi[nb.j[k] as usize] - phi[i]).dot(d) / d.norm2() * nb.w[k];
        }
        c * s
    })
}

/// The running sums of eqs. (5), (10) and (6) for one particle i, fed with its pairs in list
/// order: Σ W, Σ −W r_ij/|r_ij| and Σ (Φ_j − Φ_i)·r_ij W/|r_ij|², with r_ij = r_j − r_i.
#[derive(Clone, Copy, Debug, Default)]
pub struct PairSums {
    n: Real,
    f: Vector,
    div: Real,
}

impl PairSums {
    /// Adds the pair with weight `w`, offset `d` = r_j − r_i, `d2` = |d|², `r` = |d| and
    /// `dphi` = Φ_j − Φ_i.
    #[inline]
    pub fn add(&mut self, w: Real, d: Vector, d2: Real, r: Real, dphi: Vector) {
        self.n += w;
        self.f -= (w / r) * d;
        self.div += dphi.dot(d) / d2 * w;
    }

    /// ⟨n⟩_i, ⟨F⟩_i and ⟨∇·Φ⟩_i, with `c` = D/n⁰.
    #[inline]
    pub fn finish(self, c: Real) -> (Real, Vector, Real) {
        (self.n, c * self.f, c * self.div)
    }
}

/// Eqs. (5), (10) and (6) in one pass over the neighbour pairs: number density ⟨n⟩_i, asymmetry
/// ⟨F⟩_i and divergence ⟨∇·Φ⟩_i, each summed over the pairs in the same order as
/// [`number_density`], [`asymmetry`] and [`divergence`], so the results are identical to theirs
/// (but for the sign of an empty sum's zero, that of a dummy particle).
/// The three read the same pair data (W, and r_ij from the positions); one pass reads it once
/// (see BENCHMARKS.md). The time step forms them while it builds the lists instead
/// ([`crate::neighbors::build_into_with_sums`], the same sums in the same order).
pub fn density_asymmetry_divergence(
    nb: &Neighbors,
    r: &Reference,
    pos: &[Vector],
    phi: &[Vector],
) -> (Vec<Real>, Vec<Vector>, Vec<Real>) {
    let c = r.grad_coef();
    let len = phi.len();
    let (mut n, mut f, mut div) = (vec![0.0; len], vec![Vector::ZERO; len], vec![0.0; len]);
    (&mut n, &mut f, &mut div)
        .into_par_iter()
        .with_min_len(CHUNK)
        .enumerate()
        .for_each(|(i, (ni, fi, di))| {
            let mut sums = PairSums::default();
            for k in nb.range(i) {
                let d = nb.d(pos, i, k);
                let d2 = d.norm2();
                sums.add(nb.w[k], d, d2, d2.sqrt(), phi[nb.j[k] as usize] - phi[i]);
            }
            (*ni, *fi, *di) = sums.finish(c);
        });
    (n, f, div)
}

/// Laplacian of a vector field, eq. (7) applied per component:
/// ⟨∇²Φ⟩_i = (2D/(n⁰λ)) Σ_{j≠i} (Φ_j − Φ_i) W(|r_j − r_i|), with the Laplacian's radius.
pub fn laplacian_vector(nb: &Neighbors, r: &Reference, phi: &[Vector]) -> Vec<Vector> {
    let (c, wl) = (r.lap_coef(), nb.wl());
    per_particle(phi.len(), |i| {
        let mut s = Vector::ZERO;
        for k in nb.range(i) {
            s += wl[k] * (phi[nb.j[k] as usize] - phi[i]);
        }
        c * s
    })
}

/// Laplacian of a scalar field, eq. (7):
/// ⟨∇²φ⟩_i = (2D/(n⁰λ)) Σ_{j≠i} (φ_j − φ_i) W(|r_j − r_i|).
pub fn laplacian(nb: &Neighbors, r: &Reference, phi: &[Real]) -> Vec<Real> {
    let (c, wl) = (r.lap_coef(), nb.wl());
    per_particle(phi.len(), |i| {
        let mut s = 0.0;
        for k in nb.range(i) {
            s += wl[k] * (phi[nb.j[k] as usize] - phi[i]);
        }
        c * s
    })
}

/// The momentum-conservative gradient, eq. (3):
/// ⟨∇φ⟩_i = (D/n⁰) Σ_{j≠i} (φ_j + φ_i)/|r_j − r_i|² · (r_j − r_i) W(|r_j − r_i|).
///
/// With `dummies = (kind, ρg)` given, a dummy neighbour takes φ_j := [`dummy_pressure`].
///
/// On a regular lattice with full support it is exact for linear fields. On an irregular
/// arrangement the term 2φ_i Σ_j r_ij W/|r_ij|² no longer cancels: for the pressure it acts as
/// a repulsion from crowded neighbours, which keeps the particle distribution regular, and it
/// is what makes the pair forces equal and opposite (momentum conservation).
pub fn gradient(
    nb: &Neighbors,
    r: &Reference,
    pos: &[Vector],
    phi: &[Real],
    dummies: Option<(&[Kind], Vector)>,
) -> Vec<Vector> {
    gradient_offset(nb, r, pos, phi, dummies, Offset::Zero)
}

/// Pairs closer than this many l0 use this distance in the 1/|r_ij|² of the gradient.
///
/// The paper is silent here. Two particles that come much closer than l0 (a surge hitting a
/// wall, a jet meeting the body) make 1/|r_ij|² blow up, and one step later the pair is kicked
/// apart at hundreds of m/s (measured: the dam break at l0 = 0.002 m and the wedge at
/// l0 = 0.005 m both stopped that way). Below 0.5 l0, the collision distance, the collision
/// model is what separates such pairs; the gradient's pair force is capped at its value at
/// 0.5 l0. Pairs at the lattice distance (l0 and more) are untouched.
pub const GRADIENT_MIN_DISTANCE: Real = 0.5;

/// The local minimum P̂_i = min(φ_i, min_j φ_j) over particle i and its non-dummy neighbours.
pub fn local_minimum(nb: &Neighbors, phi: &[Real], kind: &[Kind]) -> Vec<Real> {
    per_particle(phi.len(), |i| local_minimum_at(nb, phi, kind, i))
}

/// [`local_minimum`] of particle `i`.
#[inline]
fn local_minimum_at(nb: &Neighbors, phi: &[Real], kind: &[Kind], i: usize) -> Real {
    let mut m = phi[i];
    for k in nb.range(i) {
        let j = nb.j[k] as usize;
        if kind[j] != Kind::Dummy {
            m = m.min(phi[j]);
        }
    }
    m
}

/// The per-particle offset P̂_i of [`gradient_offset`].
#[derive(Clone, Copy, Debug)]
pub enum Offset<'a> {
    /// P̂_i = 0: eq. (3) itself.
    Zero,
    /// P̂_i given for every particle.
    Given(&'a [Real]),
    /// P̂_i the [`local_minimum`] over the non-dummy particles of these kinds, formed particle
    /// by particle in the gradient's own pass: each particle's pairs are read for the minimum
    /// and then again, still in cache, for the sum (the same numbers as [`local_minimum`]
    /// followed by [`Offset::Given`], without a separate pass over all pairs).
    LocalMinimum(&'a [Kind]),
}

/// Eq. (3) with a per-particle offset P̂_i subtracted from both pressures of each pair:
/// ⟨∇φ⟩_i = (D/n⁰) Σ_{j≠i} (φ_j + φ_i − 2 P̂_i)/|r_j − r_i|² · (r_j − r_i) W(|r_j − r_i|).
///
/// With [`Offset::Zero`] this is eq. (3) itself. With P̂_i the local minimum
/// ([`local_minimum`]) the gradient of a linear field on a full lattice is unchanged, but the
/// repulsion term 2(φ_i − P̂_i) Σ r_ij W/|r_ij|² scales with the local pressure *difference*
/// instead of the pressure itself (see `step` for why that matters).
pub fn gradient_offset(
    nb: &Neighbors,
    r: &Reference,
    pos: &[Vector],
    phi: &[Real],
    dummies: Option<(&[Kind], Vector)>,
    offset: Offset,
) -> Vec<Vector> {
    let c = r.grad_coef();
    let floor2 = (GRADIENT_MIN_DISTANCE * r.l0).powi(2);
    per_particle(phi.len(), |i| {
        let mut g = Vector::ZERO;
        let base = phi[i]
            - match offset {
                Offset::Zero => 0.0,
                Offset::Given(o) => 2.0 * o[i],
                Offset::LocalMinimum(kind) => 2.0 * local_minimum_at(nb, phi, kind, i),
            };
        for k in nb.range(i) {
            let j = nb.j[k] as usize;
            let d = nb.d(pos, i, k);
            let pj = match dummies {
                Some((kind, head)) if kind[j] == Kind::Dummy => dummy_pressure(phi[i], head, d),
                _ => phi[j],
            };
            g += ((pj + base) * nb.w[k] / d.norm2().max(floor2)) * d;
        }
        c * g
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbors;
    use crate::particles::{NO_BODY, Particles};

    /// A square lattice of `n`×`n` particles of spacing `l0`, optionally jittered.
    fn lattice(n: usize, l0: Real, jitter: Real) -> Particles {
        let mut p = Particles::default();
        let mut s: u64 = 99;
        let mut rnd = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for i in 0..n {
            for j in 0..n {
                let x = (i as Real + jitter * rnd()) * l0;
                let y = (j as Real + jitter * rnd()) * l0;
                p.push(Vector::new(x, y), Kind::Fluid, NO_BODY);
            }
        }
        p
    }

    /// An `n`×`n` lattice at l0 = 0.01 m jittered by `jitter`·l0, with r_e = r_e,lap = 2.1 l0
    /// and its neighbour lists.
    fn fixture(n: usize, jitter: Real) -> (Particles, Reference, Neighbors, Real) {
        let l0 = 0.01;
        let r = Reference::new(l0, 2.1 * l0, 2.1 * l0);
        let p = lattice(n, l0, jitter);
        let nb = neighbors::build(&p, &r).unwrap();
        (p, r, nb, l0)
    }

    /// Φ = (2x + y, x − 4y), whose divergence is −2.
    fn linear_field(p: &Particles) -> Vec<Vector> {
        p.pos
            .iter()
            .map(|q| Vector::new(2.0 * q.x + q.y, q.x - 4.0 * q.y))
            .collect()
    }

    /// Particles at least `margin` spacings from the lattice edge (full support).
    fn interior(p: &Particles, n: usize, l0: Real, margin: Real) -> Vec<usize> {
        let lo = margin * l0;
        let hi = (n as Real - 1.0 - margin) * l0;
        (0..p.len())
            .filter(|&i| {
                let q = p.pos[i];
                q.x >= lo && q.x <= hi && q.y >= lo && q.y <= hi
            })
            .collect()
    }

    #[test]
    fn operators_exact_on_regular_lattice() {
        let n = 20;
        let (p, r, nb, l0) = fixture(n, 0.0);
        let inner = interior(&p, n, l0, 3.0);
        // Number density equals n0 with full support; asymmetry vanishes.
        let nd = number_density(&nb);
        let f = asymmetry(&nb, &r, &p.pos);
        // Gradient of φ = 3x − 2y + 5 is (3, −2).
        let phi: Vec<Real> = p.pos.iter().map(|q| 3.0 * q.x - 2.0 * q.y + 5.0).collect();
        let g = gradient(&nb, &r, &p.pos, &phi, None);
        // Divergence of Φ = (2x + y, x − 4y) is −2.
        let d = divergence(&nb, &r, &p.pos, &linear_field(&p));
        // Laplacian of φ = x² + 3y² is 8.
        let q2: Vec<Real> = p.pos.iter().map(|q| q.x * q.x + 3.0 * q.y * q.y).collect();
        let l = laplacian(&nb, &r, &q2);
        for &i in &inner {
            assert!((nd[i] - r.n0).abs() < 1e-12 * r.n0);
            assert!(f[i].norm() < 1e-12);
            assert!((g[i] - Vector::new(3.0, -2.0)).norm() < 1e-9, "{:?}", g[i]);
            assert!((d[i] + 2.0).abs() < 1e-9, "{}", d[i]);
            assert!((l[i] - 8.0).abs() < 1e-8, "{}", l[i]);
        }
    }

    #[test]
    fn operators_close_on_jittered_lattice() {
        // Positions jittered by ±5% of l0: the divergence is no longer exact; the tolerance
        // bounds its error on this arrangement (RMS over interior particles). The gradient of
        // eq. (3) and the Laplacian of eq. (7) are left out: neither is consistent on an
        // irregular arrangement (their zeroth- and first-order moments Σ r_ij W do not vanish),
        // which is a property of the paper's operators, not of this implementation.
        let n = 30;
        let (p, r, nb, l0) = fixture(n, 0.1);
        let inner = interior(&p, n, l0, 3.0);
        let dv = divergence(&nb, &r, &p.pos, &linear_field(&p));
        let rms = |e: &dyn Fn(usize) -> Real| {
            (inner.iter().map(|&i| e(i).powi(2)).sum::<Real>() / inner.len() as Real).sqrt()
        };
        let ed = rms(&|i| dv[i] + 2.0) / 2.0;
        assert!(ed < 0.10, "divergence relative RMS error {ed}");
    }

    #[test]
    fn fused_pass_equals_the_separate_operators() {
        let (p, r, nb, _) = fixture(25, 0.2);
        let v: Vec<Vector> = p
            .pos
            .iter()
            .map(|q| Vector::new(q.y.sin(), 3.0 * q.x * q.y))
            .collect();
        let (dn, df, dd) = density_asymmetry_divergence(&nb, &r, &p.pos, &v);
        let (sn, sf, sd) = (
            number_density(&nb),
            asymmetry(&nb, &r, &p.pos),
            divergence(&nb, &r, &p.pos, &v),
        );
        for i in 0..p.len() {
            assert_eq!(dn[i].to_bits(), sn[i].to_bits(), "n at {i}");
            assert_eq!(df[i].x.to_bits(), sf[i].x.to_bits(), "F.x at {i}");
            assert_eq!(df[i].y.to_bits(), sf[i].y.to_bits(), "F.y at {i}");
            assert_eq!(dd[i].to_bits(), sd[i].to_bits(), "div at {i}");
        }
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

    #[test]
    fn flat_surface_particle_has_reference_asymmetry() {
        let n = 20;
        let (p, r, nb, _) = fixture(n, 0.0);
        let f = asymmetry(&nb, &r, &p.pos);
        // Middle of the top row: F points up with magnitude |F|⁰.
        let i = (n / 2) * n + (n - 1);
        assert!((f[i].norm() - r.f0).abs() < 1e-12);
        assert!(f[i].y > 0.0 && f[i].x.abs() < 1e-12);
    }
}
