//! Neighbour search by a cell-linked list, and the per-pair data every operator reads.
//!
//! Space is cut into square cells of side r_max = max(r_e, r_e,lap); a particle's neighbours
//! lie in its own cell and the eight around it. Building the list is O(N): a counting sort of
//! particles by cell, then one parallel pass per particle over nine cells writing its pairs
//! (and, in [`build_into_with_sums`], summing the number density, asymmetry and divergence of
//! eqs. (5), (10) and (6) on the way). The result is a compressed list: particle `i`'s
//! neighbours are `offsets[i]..ends[i]` ([`Neighbors::range`]), and for each pair the kernel
//! weights are stored once, so the operators never recompute them. The offset
//! r_j − r_i is recomputed from the positions the lists were built at ([`Neighbors::d`]), so the
//! lists serve those positions only (r* within a step). Dummy particles get empty lists: no
//! equation is solved for them.

use crate::kernel::{Reference, weight};
use crate::math::{Real, Vector};
use crate::operators::PairSums;
use crate::particles::{Kind, Particles};
use rayon::prelude::*;

/// Particles per rayon task when building lists.
const CHUNK: usize = 1024;

/// Neighbour pairs within r_max of each particle, with their geometry.
///
/// Particle `i`'s pairs are `offsets[i]..ends[i]` of the pair arrays ([`Neighbors::range`]).
/// The lists of one chunk of particles are contiguous, and each chunk has room for a few more
/// pairs than it had at the last build: the build then writes every pair straight into its
/// place in one pass, without first counting each particle's pairs (see [`build_into`]).
/// Entries between one chunk's last pair and the next chunk's first are never read.
#[derive(Clone, Debug, Default)]
pub struct Neighbors {
    /// Start of each particle's list; length N + 1 (the last entry is the arrays' length).
    pub offsets: Vec<usize>,
    /// End of each particle's list; length N.
    pub ends: Vec<usize>,
    /// Neighbour index j of each pair.
    pub j: Vec<u32>,
    /// W(|r_j − r_i|) with radius r_e (number density, gradient, divergence, surface).
    pub w: Vec<Real>,
    /// W(|r_j − r_i|) with radius r_e,lap (Laplacian); empty when r_e,lap = r_e, where it would
    /// repeat `w` (read it through [`Neighbors::wl`]).
    pub wl: Vec<Real>,
    /// For each particle, its pairs whose neighbour is not a dummy particle and whose Laplacian
    /// weight is not zero: the neighbours that enter its row of the pressure equation
    /// (`pressure::assemble`); length N.
    pub entering: Vec<u32>,
    /// Of those, the ones whose neighbour has a higher index: the entries of the particle's
    /// row in the upper triangle of the pressure matrix, whose unknowns are numbered in
    /// particle order (`pressure::assemble`); length N.
    pub entering_up: Vec<u32>,
    /// Room for pairs of each chunk of [`CHUNK`] particles.
    room: Vec<usize>,
    /// Number of pairs.
    pairs: usize,
}

impl Neighbors {
    /// The offset r_j − r_i of pair `k` of particle `i`, from the positions `pos` the lists were
    /// built at. It is not stored: recomputed from `pos` it has the same bits as in the build,
    /// and reading two positions, mostly in cache while the particles are in cell order (the
    /// stepper reorders them every few steps), costs no more than streaming 16 bytes per pair.
    #[inline]
    pub fn d(&self, pos: &[Vector], i: usize, k: usize) -> Vector {
        pos[self.j[k] as usize] - pos[i]
    }

    /// The pair range of particle `i`.
    #[inline]
    pub fn range(&self, i: usize) -> std::ops::Range<usize> {
        self.offsets[i]..self.ends[i]
    }

    /// The Laplacian's weights of all pairs: `wl`, or `w` when both radii are the same.
    #[inline]
    pub fn wl(&self) -> &[Real] {
        if self.wl.len() == self.w.len() {
            &self.wl
        } else {
            &self.w
        }
    }

    /// Total number of pairs.
    pub fn pairs(&self) -> usize {
        self.pairs
    }
}

/// The cell grid over the particles' bounding box.
#[derive(Clone, Debug)]
pub struct CellGrid {
    origin: Vector,
    size: Real,
    nx: usize,
    ny: usize,
    /// Particles sorted by cell.
    pub sorted: Vec<u32>,
    /// Start of each cell in `sorted`; length nx·ny + 1.
    pub start: Vec<usize>,
}

impl CellGrid {
    /// Sorts particles into cells of side `size`. Fails if the box would need an absurd number
    /// of cells (a particle far outside the domain), which callers report as a blow-up.
    pub fn build(pos: &[Vector], size: Real) -> Result<Self, String> {
        // The bounding box, over chunks in parallel: minima and maxima are exact in any order.
        let empty = (
            Vector::new(Real::MAX, Real::MAX),
            Vector::new(Real::MIN, Real::MIN),
            true,
        );
        let (mut lo, mut hi, finite) = pos
            .par_chunks(4 * CHUNK)
            .map(|ps| {
                ps.iter().fold(empty, |(lo, hi, ok), p| {
                    (
                        Vector::new(lo.x.min(p.x), lo.y.min(p.y)),
                        Vector::new(hi.x.max(p.x), hi.y.max(p.y)),
                        ok && p.x.is_finite() && p.y.is_finite(),
                    )
                })
            })
            .reduce(
                || empty,
                |(l1, h1, ok1), (l2, h2, ok2)| {
                    (
                        Vector::new(l1.x.min(l2.x), l1.y.min(l2.y)),
                        Vector::new(h1.x.max(h2.x), h1.y.max(h2.y)),
                        ok1 && ok2,
                    )
                },
            );
        if !finite {
            return Err("a particle position is not finite".into());
        }
        if pos.is_empty() {
            lo = Vector::ZERO;
            hi = Vector::ZERO;
        }
        let nx = ((hi.x - lo.x) / size).floor() as usize + 1;
        let ny = ((hi.y - lo.y) / size).floor() as usize + 1;
        if (nx as f64) * (ny as f64) > 64.0 * (pos.len() as f64) + 1e6 {
            return Err(format!(
                "particles spread over {:.3} m × {:.3} m, far beyond the domain",
                hi.x - lo.x,
                hi.y - lo.y
            ));
        }
        let mut grid = CellGrid {
            origin: lo,
            size,
            nx,
            ny,
            sorted: Vec::new(),
            start: Vec::new(),
        };
        let cells: Vec<u32> = pos.par_iter().map(|p| grid.cell_of(*p) as u32).collect();
        let mut start = vec![0usize; nx * ny + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for k in 0..nx * ny {
            start[k + 1] += start[k];
        }
        let mut next = start.clone();
        let mut sorted = vec![0u32; pos.len()];
        for (i, &c) in cells.iter().enumerate() {
            sorted[next[c as usize]] = i as u32;
            next[c as usize] += 1;
        }
        grid.sorted = sorted;
        grid.start = start;
        Ok(grid)
    }

    #[inline]
    fn cell_xy(&self, p: Vector) -> (usize, usize) {
        let cx = (((p.x - self.origin.x) / self.size) as usize).min(self.nx - 1);
        let cy = (((p.y - self.origin.y) / self.size) as usize).min(self.ny - 1);
        (cx, cy)
    }

    #[inline]
    fn cell_of(&self, p: Vector) -> usize {
        let (cx, cy) = self.cell_xy(p);
        cy * self.nx + cx
    }

    /// Calls `f(s, j, r_j)` for every particle j in the 3×3 block of cells around `p`, with
    /// its position read from `spos`, the positions in cell order, and `s` its place in that
    /// order (where other per-particle data copied in cell order are found).
    #[inline]
    pub fn for_each_near(&self, p: Vector, spos: &[Vector], mut f: impl FnMut(usize, u32, Vector)) {
        let (cx, cy) = self.cell_xy(p);
        for y in cy.saturating_sub(1)..=(cy + 1).min(self.ny - 1) {
            let row = y * self.nx;
            let (x0, x1) = (cx.saturating_sub(1), (cx + 1).min(self.nx - 1));
            // Cells x0..=x1 of one row are contiguous in `sorted`.
            let (a, b) = (self.start[row + x0], self.start[row + x1 + 1]);
            for (s, (j, q)) in self.sorted[a..b].iter().zip(&spos[a..b]).enumerate() {
                f(a + s, *j, *q);
            }
        }
    }
}

/// Builds the neighbour lists of all particles at their current positions.
///
/// One parallel pass over the cells writes each chunk of particles' pairs into their place
/// (counted first only when there is no room laid out yet, see [`Neighbors`]). The cell grid
/// keeps a copy of the positions in cell order, so the inner loop reads memory contiguously
/// whatever the particle order.
pub fn build(particles: &Particles, reference: &Reference) -> Result<Neighbors, String> {
    let mut nb = Neighbors::default();
    build_into(particles, reference, &mut nb)?;
    Ok(nb)
}

/// [`build`] into the arrays of `nb`, which are reused: a time step's lists have nearly the
/// length of the previous step's, so after the first step the pair arrays are neither
/// allocated nor cleared (about 20 MB per step at 125 000 particles, 12 bytes per pair), only
/// overwritten, each chunk of particles in the room its last build left it.
pub fn build_into(
    particles: &Particles,
    reference: &Reference,
    nb: &mut Neighbors,
) -> Result<(), String> {
    build_lists(particles, reference, nb, None)
}

/// ⟨n⟩_i, ⟨F⟩_i and ⟨∇·u⟩_i of every particle, eqs. (5), (10) and (6).
pub type DensityAsymmetryDivergence = (Vec<Real>, Vec<Vector>, Vec<Real>);

/// [`build_into`], forming in the same pass the number density, the asymmetry vector and the
/// divergence of the particles' velocities, eqs. (5), (10) and (6), exactly as
/// [`crate::operators::density_asymmetry_divergence`] forms them from the finished lists (the same
/// [`PairSums`] fed with the same pairs in the same order, so the same bits). The pass that
/// writes a pair has its offset, distance and weight at hand; forming the sums there saves a
/// second pass over the 1.6 million pairs of a 125 000-particle step (BENCHMARKS.md). The
/// velocities are read from a copy in cell order, like the positions.
///
/// The sums are written into the arrays of `out`, resized to the number of particles (the
/// caller keeps them from step to step: every entry is overwritten, so they are neither
/// allocated nor cleared, which for 4 MB of fresh zeroed arrays took 0.5 ms of one thread per
/// step, BENCHMARKS.md).
pub fn build_into_with_sums(
    particles: &Particles,
    reference: &Reference,
    nb: &mut Neighbors,
    out: &mut DensityAsymmetryDivergence,
) -> Result<(), String> {
    let n = particles.len();
    out.0.resize(n, 0.0);
    out.1.resize(n, Vector::ZERO);
    out.2.resize(n, 0.0);
    build_lists(
        particles,
        reference,
        nb,
        Some((&mut out.0, &mut out.1, &mut out.2)),
    )
}

/// The output slices of [`build_into_with_sums`] (one chunk of particles, or all of them).
type SumsOut<'a> = (&'a mut [Real], &'a mut [Vector], &'a mut [Real]);

/// The build of [`build_into`], with the sums of [`build_into_with_sums`] when `sums` is given.
///
/// The lists are written in one pass over the candidates, each chunk of particles into the
/// room the last build left it. Only on the first build, after the number of particles
/// changed, or when a chunk outgrew its room, are the pairs of each chunk counted first (a
/// second test of every candidate, 3.4–4.5 ms of a 125 000-particle build that took 11–16 ms
/// with it, BENCHMARKS.md) and the room laid out anew.
fn build_lists(
    particles: &Particles,
    reference: &Reference,
    nb: &mut Neighbors,
    mut sums: Option<SumsOut>,
) -> Result<(), String> {
    let (re, rel) = (reference.re, reference.re_lap);
    let rmax = re.max(rel);
    let grid = CellGrid::build(&particles.pos, rmax)?;
    let pos = &particles.pos;
    let kind = &particles.kind;
    let n = particles.len();
    let rmax2 = rmax * rmax;
    let spos: Vec<Vector> = grid.sorted.par_iter().map(|&j| pos[j as usize]).collect();
    // The velocities in cell order, for the sums.
    let vel = &particles.vel;
    let svel: Vec<Vector> = if sums.is_some() {
        grid.sorted.par_iter().map(|&j| vel[j as usize]).collect()
    } else {
        Vec::new()
    };
    let skind: Vec<Kind> = grid.sorted.par_iter().map(|&j| kind[j as usize]).collect();
    let lists = Lists {
        grid: &grid,
        spos: &spos,
        svel: &svel,
        skind: &skind,
        pos,
        vel,
        kind,
        re,
        rel,
        rmax2,
        coef: reference.grad_coef(),
    };
    let nchunks = n.div_ceil(CHUNK);
    if nb.room.len() != nchunks || nb.ends.len() != n {
        nb.room.clear();
    }
    loop {
        if nb.room.is_empty() {
            nb.room = (0..nchunks)
                .into_par_iter()
                .map(|c| {
                    let pairs: usize = (c * CHUNK..((c + 1) * CHUNK).min(n))
                        .map(|i| lists.count(i))
                        .sum();
                    pairs + pairs / ROOM_SLACK + ROOM_EXTRA
                })
                .collect();
        }
        let reborrowed = sums
            .as_mut()
            .map(|(sn, sf, sd)| (&mut **sn, &mut **sf, &mut **sd));
        if lists.write(nb, reborrowed) {
            return Ok(());
        }
        nb.room.clear();
    }
}

/// Room left for a chunk's pairs beyond those of its last build: a 1/`ROOM_SLACK` part more,
/// plus `ROOM_EXTRA` pairs. Between reorderings a chunk holds the same particles and its
/// count of pairs changes by a few per step; 6 % is about 800 pairs per chunk of 1024
/// particles, and costs 1.2 MB at 125 000 particles.
const ROOM_SLACK: usize = 16;
/// See [`ROOM_SLACK`].
const ROOM_EXTRA: usize = 64;

/// What one build reads: the particles, in their order and in cell order, and the radii.
struct Lists<'a> {
    grid: &'a CellGrid,
    spos: &'a [Vector],
    svel: &'a [Vector],
    skind: &'a [Kind],
    pos: &'a [Vector],
    vel: &'a [Vector],
    kind: &'a [Kind],
    re: Real,
    rel: Real,
    rmax2: Real,
    coef: Real,
}

impl Lists<'_> {
    /// A pair is kept when 0 < d² < r_max²: a coincident pair (d = 0) has no direction.
    #[inline]
    fn keep(&self, d2: Real) -> bool {
        d2 < self.rmax2 && d2 > 0.0
    }

    /// The number of pairs of particle `i`.
    fn count(&self, i: usize) -> usize {
        if self.kind[i] == Kind::Dummy {
            return 0;
        }
        let pi = self.pos[i];
        let mut c = 0;
        self.grid.for_each_near(pi, self.spos, |_, _, pj| {
            c += self.keep((pj - pi).norm2()) as usize;
        });
        c
    }

    /// Writes every chunk's lists into its room in `nb` (and the sums of eqs. (5), (10), (6)
    /// into `sums`); false if a chunk did not fit, and `nb` must then be laid out anew.
    fn write(&self, nb: &mut Neighbors, sums: Option<SumsOut>) -> bool {
        let n = self.pos.len();
        // With r_e = r_e,lap (the paper's cases) both weights are the same number: computed
        // and stored once (see `Neighbors::wl`).
        let same_radius = self.re == self.rel;
        let total: usize = nb.room.iter().sum();
        nb.offsets.resize(n + 1, 0);
        nb.offsets[n] = total;
        nb.ends.resize(n, 0);
        nb.entering.resize(n, 0);
        nb.entering_up.resize(n, 0);
        // `resize` keeps the old contents and fills only what grows: every entry read is
        // overwritten.
        nb.j.resize(total, 0);
        nb.w.resize(total, 0.0);
        nb.wl.resize(if same_radius { 0 } else { total }, 0.0);
        // Cut the arrays into one disjoint piece per chunk of particles.
        let mut pieces = Vec::with_capacity(nb.room.len());
        {
            let (mut js, mut ws, mut wls) = (&mut nb.j[..], &mut nb.w[..], &mut nb.wl[..]);
            let (mut starts, mut ends) = (&mut nb.offsets[..n], &mut nb.ends[..]);
            let mut entering = &mut nb.entering[..];
            let mut entering_up = &mut nb.entering_up[..];
            let mut sums = sums;
            let mut base = 0;
            for (c, &room) in nb.room.iter().enumerate() {
                let (first, last) = (c * CHUNK, ((c + 1) * CHUNK).min(n));
                let (a, ra) = std::mem::take(&mut js).split_at_mut(room);
                let (b, rb) = std::mem::take(&mut ws).split_at_mut(room);
                let (d, rd) =
                    std::mem::take(&mut wls).split_at_mut(if same_radius { 0 } else { room });
                let (e, re) = std::mem::take(&mut starts).split_at_mut(last - first);
                let (f, rf) = std::mem::take(&mut ends).split_at_mut(last - first);
                let (g, rg) = std::mem::take(&mut entering).split_at_mut(last - first);
                let (h, rh) = std::mem::take(&mut entering_up).split_at_mut(last - first);
                let piece_sums = sums.take().map(|(sn, sf, sd)| {
                    let (n0, n1) = sn.split_at_mut(last - first);
                    let (f0, f1) = sf.split_at_mut(last - first);
                    let (d0, d1) = sd.split_at_mut(last - first);
                    sums = Some((n1, f1, d1));
                    (n0, f0, d0)
                });
                pieces.push((first..last, base, (a, b, d), (e, f, g, h), piece_sums));
                (js, ws, wls, starts, ends, entering, entering_up) = (ra, rb, rd, re, rf, rg, rh);
                base += room;
            }
        }
        let written: Option<usize> = pieces
            .into_par_iter()
            .map(
                |(range, base, (js, ws, wls), (starts, ends, entering, entering_up), mut out)| {
                    let first = range.start;
                    let room = js.len();
                    let mut k = 0;
                    let mut fits = true;
                    for i in range {
                        let o = i - first;
                        starts[o] = base + k;
                        let mut acc = PairSums::default();
                        let (mut enter, mut enter_up) = (0, 0);
                        if self.kind[i] != Kind::Dummy {
                            let (pi, ui) = (self.pos[i], self.vel[i]);
                            self.grid.for_each_near(pi, self.spos, |s, j, pj| {
                                let d = pj - pi;
                                let d2 = d.norm2();
                                if self.keep(d2) {
                                    if k == room {
                                        fits = false;
                                        return;
                                    }
                                    let r = d2.sqrt();
                                    let w = weight(r, self.re);
                                    js[k] = j;
                                    ws[k] = w;
                                    let wl = if same_radius {
                                        w
                                    } else {
                                        let wl = weight(r, self.rel);
                                        wls[k] = wl;
                                        wl
                                    };
                                    let enters = wl != 0.0 && self.skind[s] != Kind::Dummy;
                                    enter += enters as u32;
                                    enter_up += (enters && j as usize > i) as u32;
                                    if out.is_some() {
                                        acc.add(w, d, d2, r, self.svel[s] - ui);
                                    }
                                    k += 1;
                                }
                            });
                        }
                        ends[o] = base + k;
                        entering[o] = enter;
                        entering_up[o] = enter_up;
                        if let Some((sn, sf, sd)) = out.as_mut() {
                            (sn[o], sf[o], sd[o]) = acc.finish(self.coef);
                        }
                    }
                    fits.then_some(k)
                },
            )
            .sum();
        match written {
            Some(pairs) => {
                nb.pairs = pairs;
                true
            }
            None => false,
        }
    }
}

/// A permutation that lists particles cell by cell (row-major cells), for memory locality:
/// neighbours in space become neighbours in memory.
pub fn cell_order(particles: &Particles, cell: Real) -> Result<Vec<u32>, String> {
    Ok(CellGrid::build(&particles.pos, cell)?.sorted)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::NO_BODY;

    #[test]
    fn cell_list_matches_brute_force() {
        let mut p = Particles::default();
        let mut s: u64 = 12345;
        for _ in 0..2000 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let x = (s >> 11) as f64 / (1u64 << 53) as f64;
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let y = (s >> 11) as f64 / (1u64 << 53) as f64;
            p.push(Vector::new(x, 0.5 * y), Kind::Fluid, NO_BODY);
        }
        // And a lattice whose points lie on or next to cell edges (a point at the origin puts
        // the grid's origin there; cells of r_max = 0.03 m, points every r_max/2), pairs of
        // them r_max apart up to rounding.
        p.push(Vector::ZERO, Kind::Fluid, NO_BODY);
        for a in 0..40 {
            for b in 0..20 {
                p.push(
                    Vector::new(0.21 + 0.015 * a as f64, 0.12 + 0.015 * b as f64),
                    Kind::Fluid,
                    NO_BODY,
                );
            }
        }
        let r = Reference::new(0.01, 0.021, 0.03);
        let nb = build(&p, &r).unwrap();
        for i in 0..p.len() {
            let mut want: Vec<u32> = (0..p.len() as u32)
                .filter(|&j| j as usize != i && (p.pos[j as usize] - p.pos[i]).norm() < 0.03)
                .collect();
            let mut got: Vec<u32> = nb.j[nb.range(i)].to_vec();
            want.sort();
            got.sort();
            assert_eq!(want, got, "particle {i}");
        }
    }

    #[test]
    fn lists_built_into_kept_arrays_equal_fresh_ones() {
        // Clouds built one after the other into the same arrays: more particles, then fewer
        // (laid out anew), the same number moved a little (written into the room of the last
        // build), squeezed into a smaller box (chunks outgrow their room) and spread out again.
        // Stale entries must never show.
        let cloud = |n: usize, seed: u64, w: f64, h: f64| {
            let mut p = Particles::default();
            let mut s = seed;
            for _ in 0..n {
                let mut next = || {
                    s = s
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (s >> 11) as f64 / (1u64 << 53) as f64
                };
                let (x, y) = (next(), next());
                p.push(Vector::new(w * x, h * y), Kind::Fluid, NO_BODY);
            }
            p
        };
        for r in [
            Reference::new(0.01, 0.021, 0.021),
            Reference::new(0.01, 0.021, 0.031),
        ] {
            let mut kept = Neighbors::default();
            for (n, seed, w, h) in [
                (3000, 1, 0.3, 0.2),
                (800, 2, 0.3, 0.2),
                (3000, 3, 0.3, 0.2),
                (3000, 3, 0.301, 0.2),
                (3000, 4, 0.2, 0.15),
                (3000, 5, 0.3, 0.2),
            ] {
                let p = cloud(n, seed, w, h);
                build_into(&p, &r, &mut kept).unwrap();
                let fresh = build(&p, &r).unwrap();
                assert_eq!(kept.offsets.len(), n + 1);
                assert_eq!(kept.pairs(), fresh.pairs());
                for i in 0..n {
                    let (a, b) = (kept.range(i), fresh.range(i));
                    assert_eq!(kept.j[a.clone()], fresh.j[b.clone()], "particle {i}");
                    assert_eq!(kept.w[a.clone()], fresh.w[b.clone()], "particle {i}");
                    assert_eq!(kept.wl()[a], fresh.wl()[b], "particle {i}");
                }
            }
        }
    }

    #[test]
    fn sums_formed_in_the_build_equal_the_operator_on_the_lists() {
        // A cloud of fluid, wall and dummy particles with random velocities (more than one
        // chunk of particles), with equal and with different radii for the Laplacian.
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
        for r in [
            Reference::new(0.01, 0.021, 0.021),
            Reference::new(0.01, 0.021, 0.03),
        ] {
            let mut nb = Neighbors::default();
            // Output arrays of another length and with stale values: resized and overwritten.
            let mut out = (
                vec![7.0; 3],
                vec![Vector::new(1.0, 2.0); 5000],
                vec![-1.0; 10],
            );
            build_into_with_sums(&p, &r, &mut nb, &mut out).unwrap();
            let (n, f, div) = out;
            let plain = build(&p, &r).unwrap();
            assert_eq!(
                (&nb.offsets, &nb.j, &nb.w, &nb.wl),
                (&plain.offsets, &plain.j, &plain.w, &plain.wl)
            );
            let (n2, f2, div2) =
                crate::operators::density_asymmetry_divergence(&nb, &r, &p.pos, &p.vel);
            let bits = |v: &[Real]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let vbits = |v: &[Vector]| {
                v.iter()
                    .map(|x| (x.x.to_bits(), x.y.to_bits()))
                    .collect::<Vec<_>>()
            };
            assert_eq!(bits(&n), bits(&n2));
            assert_eq!(vbits(&f), vbits(&f2));
            assert_eq!(bits(&div), bits(&div2));
            assert!(n.iter().any(|&x| x > 0.0) && div.iter().any(|&x| x != 0.0));
        }
    }
}
