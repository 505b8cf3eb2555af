//! Compressed sparse row matrices and the few kernels the pressure solvers need.
//!
//! The pressure Poisson matrix is assembled straight into this form from the neighbour lists
//! (no triplets), one row per unknown: the diagonal first, then the unknown neighbours in the
//! order of the particle's neighbour list. No kernel here needs sorted columns; the AMG's
//! products sort the rows they form.

use rayon::prelude::*;

/// Rows per rayon task in the parallel kernels: large enough that task overhead is small.
pub const ROW_CHUNK: usize = 2048;

/// A square or rectangular sparse matrix in compressed sparse row form.
#[derive(Clone, Debug, Default)]
pub struct Csr {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Row pointers: row `i` holds entries `indptr[i]..indptr[i + 1]`.
    pub indptr: Vec<usize>,
    /// Column index of each entry.
    pub indices: Vec<u32>,
    /// Value of each entry.
    pub values: Vec<f64>,
}

impl Csr {
    /// An empty matrix with the given shape and room for `nnz` entries.
    pub fn with_capacity(nrows: usize, ncols: usize, nnz: usize) -> Self {
        let mut indptr = Vec::with_capacity(nrows + 1);
        indptr.push(0);
        Csr {
            nrows,
            ncols,
            indptr,
            indices: Vec::with_capacity(nnz),
            values: Vec::with_capacity(nnz),
        }
    }

    /// Builds a matrix from (row, column, value) triplets; duplicates are summed.
    /// Meant for tests and small matrices: the solver assembles rows directly.
    pub fn from_triplets(nrows: usize, ncols: usize, triplets: &[(usize, usize, f64)]) -> Self {
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); nrows];
        for &(i, j, v) in triplets {
            rows[i].push((j as u32, v));
        }
        let mut m = Csr::with_capacity(nrows, ncols, triplets.len());
        for row in rows.iter_mut() {
            row.sort_by_key(|e| e.0);
            let mut last: Option<u32> = None;
            for &(j, v) in row.iter() {
                if last == Some(j) {
                    *m.values.last_mut().unwrap() += v;
                } else {
                    m.indices.push(j);
                    m.values.push(v);
                    last = Some(j);
                }
            }
            m.indptr.push(m.indices.len());
        }
        m
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.indices.len()
    }

    /// The entries of row `i` as (columns, values).
    #[inline]
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let (a, b) = (self.indptr[i], self.indptr[i + 1]);
        (&self.indices[a..b], &self.values[a..b])
    }

    /// The diagonal (zero where a row stores no diagonal entry).
    pub fn diagonal(&self) -> Vec<f64> {
        (0..self.nrows)
            .map(|i| {
                let (c, v) = self.row(i);
                c.iter()
                    .zip(v)
                    .find(|(j, _)| **j as usize == i)
                    .map_or(0.0, |(_, v)| *v)
            })
            .collect()
    }

    /// y = A x, rows in parallel.
    pub fn matvec(&self, x: &[f64], y: &mut [f64]) {
        debug_assert_eq!(x.len(), self.ncols);
        debug_assert_eq!(y.len(), self.nrows);
        rows_into(y, |i| self.row_dot(i, x));
    }

    /// y = A x and returns x·y, in one pass (rows in parallel). The dot product is summed like
    /// [`dot`]: per chunk of [`ROW_CHUNK`] rows in row order, then the chunks in order, so the
    /// result is the same as `matvec` followed by `dot(x, y)` for any number of threads.
    pub fn matvec_dot(&self, x: &[f64], y: &mut [f64]) -> f64 {
        debug_assert_eq!(x.len(), self.ncols);
        debug_assert_eq!(y.len(), self.nrows);
        rows_into_dot(x, y, |i| self.row_dot(i, x))
    }

    /// (A x)_i for one row.
    #[inline]
    pub fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        let (c, v) = self.row(i);
        sparse_dot(c, v, x)
    }

    /// The transpose, in CSR form (columns sorted).
    pub fn transpose(&self) -> Csr {
        let mut count = vec![0usize; self.ncols + 1];
        for &j in &self.indices {
            count[j as usize + 1] += 1;
        }
        for k in 0..self.ncols {
            count[k + 1] += count[k];
        }
        let indptr = count.clone();
        let mut next = count;
        let mut indices = vec![0u32; self.nnz()];
        let mut values = vec![0.0; self.nnz()];
        for i in 0..self.nrows {
            let (c, v) = self.row(i);
            for (j, a) in c.iter().zip(v) {
                let p = next[*j as usize];
                indices[p] = i as u32;
                values[p] = *a;
                next[*j as usize] += 1;
            }
        }
        Csr {
            nrows: self.ncols,
            ncols: self.nrows,
            indptr,
            indices,
            values,
        }
    }
}

/// The size from which the pressure matrix is also written as [`NarrowValues`] for CG's
/// products: between the sizes where the narrow product was measured slower (1.56 million
/// entries) and faster (6 million).
pub const NARROW_MIN_ENTRIES: usize = 3_000_000;

/// The values of a [`Csr`] as its products read them when they fit: each row's first entry
/// (the diagonal, in the pressure matrix) in `f64`, the others in `f32`, over the matrix's own
/// row pointers and column indices. A product then streams 8 bytes per entry instead of 12,
/// which is what it is limited by once the matrix no longer stays in cache (≈ 470 000
/// unknowns and more; BENCHMARKS.md). The copy is exact or not used: [`NarrowValues::assign`]
/// reports whether every entry but the rows' first converts to `f32` and back unchanged
/// ([`crate::pressure::assemble`] rounds the pressure matrix's weights to `f32` so that it
/// does), and [`NarrowValues::row_dot`] sums the terms in the order of [`sparse_dot`], so the
/// products have the bits of [`Csr::row_dot`].
///
/// Where the matrix stays in cache the narrow product is a little slower than the full one
/// (its conversions cost more than the bytes they save): 0.50–0.52 against 0.47 ms at 121 698
/// unknowns. Where it does not, it is faster: 2.0–2.3 against 2.7–3.8 ms at 465 000 (2
/// threads; BENCHMARKS.md). The pressure system is written with a narrow copy from
/// [`NARROW_MIN_ENTRIES`] entries on.
#[derive(Clone, Debug, Default)]
pub struct NarrowValues {
    /// The first entry of each row (0 for an empty row).
    first: Vec<f64>,
    /// Every entry in `f32`, at the matrix's positions; a row's first position is not read.
    rest: Vec<f32>,
}

impl NarrowValues {
    /// Makes `self` the narrow copy of `a`'s values, reusing its storage, and returns true if
    /// it is exact; if not, `self` is left empty (and so is never used for `a`).
    pub fn assign(&mut self, a: &Csr) -> bool {
        const ENTRIES: usize = 16 * ROW_CHUNK;
        self.rest.resize(a.nnz(), 0.0);
        // Every entry rounded, counting those that change: a straight pass over the values
        // (the rows' first entries, kept in `f64`, are discounted below).
        let changed: usize = self
            .rest
            .par_chunks_mut(ENTRIES)
            .zip(a.values.par_chunks(ENTRIES))
            .map(|(o, v)| {
                let mut changed = 0;
                for (o, v) in o.iter_mut().zip(v) {
                    *o = *v as f32;
                    changed += (f64::from(*o) != *v) as usize;
                }
                changed
            })
            .sum();
        self.first.resize(a.nrows, 0.0);
        let changed_first: usize = self
            .first
            .par_chunks_mut(ROW_CHUNK)
            .enumerate()
            .map(|(c, f)| {
                let mut changed = 0;
                for (k, fi) in f.iter_mut().enumerate() {
                    let i = c * ROW_CHUNK + k;
                    let (lo, hi) = (a.indptr[i], a.indptr[i + 1]);
                    *fi = if lo < hi { a.values[lo] } else { 0.0 };
                    changed += (lo < hi && f64::from(*fi as f32) != *fi) as usize;
                }
                changed
            })
            .sum();
        let exact = changed == changed_first;
        if !exact {
            self.first.clear();
            self.rest.clear();
        }
        exact
    }

    /// The storage for a matrix of `nrows` rows and `nnz` entries, for a writer that fills it
    /// row by row ([`crate::pressure::assemble`]): the rows' first entries and all entries.
    pub fn storage(&mut self, nrows: usize, nnz: usize) -> (&mut [f64], &mut [f32]) {
        self.first.resize(nrows, 0.0);
        self.rest.resize(nnz, 0.0);
        (&mut self.first, &mut self.rest)
    }

    /// Sets row `i`'s first entry (after `a`'s changed).
    pub fn set_first(&mut self, i: usize, v: f64) {
        self.first[i] = v;
    }

    /// Whether no copy is held.
    pub fn is_empty(&self) -> bool {
        self.first.is_empty() && self.rest.is_empty()
    }

    /// Whether `self` is the exact narrow copy of `a` (what [`NarrowValues::assign`] would make
    /// of it, and exact).
    pub fn is_copy_of(&self, a: &Csr) -> bool {
        self.first.len() == a.nrows
            && self.rest.len() == a.nnz()
            && (0..a.nrows).all(|i| {
                let (lo, hi) = (a.indptr[i], a.indptr[i + 1]);
                (lo..hi).all(|k| {
                    let v = a.values[k];
                    if k == lo {
                        self.first[i].to_bits() == v.to_bits()
                    } else {
                        f64::from(self.rest[k]).to_bits() == v.to_bits()
                    }
                })
            })
    }

    /// (A x)_i for one row of `a`, the matrix `self` was assigned from: the bits of
    /// [`Csr::row_dot`] (the same products, summed in the same two interleaved partial sums).
    #[inline]
    pub fn row_dot(&self, a: &Csr, i: usize, x: &[f64]) -> f64 {
        let (lo, hi) = (a.indptr[i], a.indptr[i + 1]);
        let Some((&c0, c)) = a.indices[lo..hi].split_first() else {
            return 0.0;
        };
        let v = &self.rest[lo + 1..hi];
        // Positions 0, 2, 4, … go to the first partial sum, 1, 3, 5, … to the second, as in
        // `sparse_dot`; position 0 is the row's first entry.
        let mut s = [0.0 + self.first[i] * x[c0 as usize], 0.0];
        let (cc, vc) = (c.chunks_exact(2), v.chunks_exact(2));
        let (cr, vr) = (cc.remainder(), vc.remainder());
        for (c2, v2) in cc.zip(vc) {
            s[1] += f64::from(v2[0]) * x[c2[0] as usize];
            s[0] += f64::from(v2[1]) * x[c2[1] as usize];
        }
        if let (Some(j), Some(a)) = (cr.first(), vr.first()) {
            s[1] += f64::from(*a) * x[*j as usize];
        }
        s[0] + s[1]
    }

    /// y = A x, rows in parallel (the bits of [`Csr::matvec`]).
    pub fn matvec(&self, a: &Csr, x: &[f64], y: &mut [f64]) {
        debug_assert_eq!(x.len(), a.ncols);
        debug_assert_eq!(y.len(), a.nrows);
        rows_into(y, |i| self.row_dot(a, i, x));
    }

    /// y = A x and returns x·y (the bits of [`Csr::matvec_dot`]).
    pub fn matvec_dot(&self, a: &Csr, x: &[f64], y: &mut [f64]) -> f64 {
        debug_assert_eq!(x.len(), a.ncols);
        debug_assert_eq!(y.len(), a.nrows);
        rows_into_dot(x, y, |i| self.row_dot(a, i, x))
    }
}

/// `y_i ← row(i)` for every row, in parallel over chunks of [`ROW_CHUNK`] rows.
fn rows_into(y: &mut [f64], row: impl Fn(usize) -> f64 + Sync) {
    y.par_chunks_mut(ROW_CHUNK).enumerate().for_each(|(c, ys)| {
        let base = c * ROW_CHUNK;
        for (k, yi) in ys.iter_mut().enumerate() {
            *yi = row(base + k);
        }
    });
}

/// [`rows_into`], returning x·y summed like [`dot`] (per chunk in row order, then the chunks in
/// order), so that it does not depend on the number of threads.
fn rows_into_dot(x: &[f64], y: &mut [f64], row: impl Fn(usize) -> f64 + Sync) -> f64 {
    sum_by_chunks(y.par_chunks_mut(ROW_CHUNK), |base, ys| {
        let mut s = 0.0;
        for (k, yi) in ys.iter_mut().enumerate() {
            *yi = row(base + k);
            s += x[base + k] * *yi;
        }
        s
    })
}

/// `Σ_k v_k x[c_k]`, the product of one sparse row with a dense vector, summed in two
/// interleaved partial sums (even and odd positions, added at the end): a fixed order, so the
/// result does not depend on the number of threads. One running sum makes each row a chain of
/// dependent additions whose latency, not the memory traffic, sets the speed of the products
/// with the short rows of the pressure matrix and its AMG levels; two chains halve that (the
/// kept-hierarchy CG solve of the mid-impact wedge step −13 %, four chains gained less;
/// BENCHMARKS.md).
#[inline]
pub fn sparse_dot<T: Copy + Into<f64>>(c: &[u32], v: &[T], x: &[f64]) -> f64 {
    let mut s = [0.0f64; 2];
    let (cc, vc) = (c.chunks_exact(2), v.chunks_exact(2));
    let (cr, vr) = (cc.remainder(), vc.remainder());
    for (c2, v2) in cc.zip(vc) {
        s[0] += v2[0].into() * x[c2[0] as usize];
        s[1] += v2[1].into() * x[c2[1] as usize];
    }
    if let (Some(j), Some(a)) = (cr.first(), vr.first()) {
        s[0] += (*a).into() * x[*j as usize];
    }
    s[0] + s[1]
}

/// `out` ← the start offsets `0, l_0, l_0 + l_1, …` of compressed rows (or lists) with the
/// lengths `lengths` (`lengths.len() + 1` entries), reusing `out`'s storage.
pub fn row_offsets(lengths: &[usize], out: &mut Vec<usize>) {
    out.resize(lengths.len() + 1, 0);
    out[0] = 0;
    let mut total = 0;
    for (o, l) in out[1..].iter_mut().zip(lengths) {
        total += l;
        *o = total;
    }
}

/// `Σ_c f(c · ROW_CHUNK, item_c)` over `chunks`, an indexed parallel iterator over chunks of
/// [`ROW_CHUNK`] rows (one vector's chunks, or several vectors' zipped): the terms are evaluated
/// in parallel and added in chunk order. Every chunked sum of the solvers is taken this way, so
/// a pass that forms its share of a dot product gives the bits of [`dot`], for any number of
/// threads.
pub fn sum_by_chunks<I>(chunks: I, f: impl Fn(usize, I::Item) -> f64 + Sync + Send) -> f64
where
    I: IndexedParallelIterator,
{
    let partial: Vec<f64> = chunks
        .enumerate()
        .map(|(c, item)| f(c * ROW_CHUNK, item))
        .collect();
    partial.iter().sum()
}

/// Dot product, summed in fixed-size chunks in a fixed order so the result does not depend on
/// the number of threads.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    sum_by_chunks(
        a.par_chunks(ROW_CHUNK).zip(b.par_chunks(ROW_CHUNK)),
        |_, (x, y)| chunk_dot(x, y),
    )
}

/// `Σ a_i b_i` over one chunk of [`ROW_CHUNK`] entries, summed in order as [`dot`] sums each
/// chunk: a pass that writes a chunk of one factor can form its share of a dot product with
/// the same bits.
#[inline]
pub fn chunk_dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p * q).sum::<f64>()
}

/// Euclidean norm, thread-count independent like [`dot`].
pub fn norm(a: &[f64]) -> f64 {
    dot(a, a).sqrt()
}

/// y ← y + α x.
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    y.par_chunks_mut(ROW_CHUNK)
        .zip(x.par_chunks(ROW_CHUNK))
        .for_each(|(ys, xs)| {
            for (yi, xi) in ys.iter_mut().zip(xs) {
                *yi += alpha * xi;
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 2D 5-point-like matrix with rows of 1 to 9 entries, diagonal first, off-diagonal
    /// values `f32` numbers and diagonals not (their `f64` sums).
    fn mixed_rows() -> Csr {
        let n = 3000;
        let mut t = Vec::new();
        for i in 0..n {
            let mut d = 0.0;
            for k in 0..(i % 9) {
                let j = (i * 7 + k * 13 + 1) % n;
                let w = (0.1 + ((i * 31 + k * 17) % 97) as f64 / 97.0) as f32 as f64 / 3.0;
                let w = w as f32 as f64;
                t.push((i, j, -w));
                d += w * 1.000_000_1;
            }
            t.push((i, i, d + 1.0 / 3.0));
        }
        let m = Csr::from_triplets(n, n, &t);
        // Diagonal first in every row, as the pressure matrix stores it.
        let mut out = Csr::with_capacity(n, n, m.nnz());
        for i in 0..n {
            let (c, v) = m.row(i);
            let k = c.iter().position(|&j| j as usize == i).unwrap();
            out.indices.push(c[k]);
            out.values.push(v[k]);
            for (q, (&j, &a)) in c.iter().zip(v).enumerate() {
                if q != k {
                    out.indices.push(j);
                    out.values.push(a);
                }
            }
            out.indptr.push(out.indices.len());
        }
        out
    }

    #[test]
    fn narrow_products_have_the_bits_of_the_full_ones() {
        let a = mixed_rows();
        assert!(a.diagonal().iter().any(|&d| f64::from(d as f32) != d));
        let mut nv = NarrowValues::default();
        assert!(nv.assign(&a));
        assert!(nv.is_copy_of(&a));
        let x: Vec<f64> = (0..a.ncols)
            .map(|i| ((i * 37 % 101) as f64 - 50.0) / 7.0)
            .collect();
        let (mut y1, mut y2) = (vec![0.0; a.nrows], vec![0.0; a.nrows]);
        let d1 = a.matvec_dot(&x, &mut y1);
        let d2 = nv.matvec_dot(&a, &x, &mut y2);
        assert_eq!(d1.to_bits(), d2.to_bits());
        assert!(y1.iter().zip(&y2).all(|(p, q)| p.to_bits() == q.to_bits()));
        nv.matvec(&a, &x, &mut y2);
        assert!(y1.iter().zip(&y2).all(|(p, q)| p.to_bits() == q.to_bits()));
    }

    #[test]
    fn a_value_that_is_not_an_f32_number_refuses_the_narrow_copy() {
        let mut a = mixed_rows();
        let mut nv = NarrowValues::default();
        // An off-diagonal entry (the second of row 5) that f32 cannot hold.
        let k = a.indptr[5] + 1;
        a.values[k] += 1e-12;
        assert!(!nv.assign(&a));
        assert!(!nv.is_copy_of(&a));
        assert!(nv.is_empty());
    }

    #[test]
    fn triplets_sum_duplicates_and_transpose_round_trips() {
        let m = Csr::from_triplets(2, 3, &[(0, 2, 1.0), (0, 0, 2.0), (0, 2, 0.5), (1, 1, 3.0)]);
        assert_eq!(m.indptr, vec![0, 2, 3]);
        assert_eq!(m.indices, vec![0, 2, 1]);
        assert_eq!(m.values, vec![2.0, 1.5, 3.0]);
        let t = m.transpose();
        assert_eq!((t.nrows, t.ncols), (3, 2));
        let tt = t.transpose();
        assert_eq!(tt.indptr, m.indptr);
        assert_eq!(tt.indices, m.indices);
        assert_eq!(tt.values, m.values);
        let mut y = vec![0.0; 2];
        m.matvec(&[1.0, 2.0, 4.0], &mut y);
        assert_eq!(y, vec![8.0, 6.0]);
    }
}
