use super::amg::*;
use super::csr::*;
use super::csr::NarrowValues;
use super::precond::Preconditioner;
use super::solver::{Cg, PrecondKind, PressureSolver};
use std::time::Instant;

pub(crate) fn load(path: &str) -> (Csr, Vec<f64>, Vec<f64>) {
    let b = std::fs::read(path).unwrap();
    let mut o = 0;
    let u64r = |o: &mut usize| {
        let v = u64::from_le_bytes(b[*o..*o + 8].try_into().unwrap());
        *o += 8;
        v
    };
    let n = u64r(&mut o) as usize;
    let nnz = u64r(&mut o) as usize;
    let indptr: Vec<usize> = (0..=n).map(|_| u64r(&mut o) as usize).collect();
    let indices: Vec<u32> = (0..nnz)
        .map(|k| u32::from_le_bytes(b[o + 4 * k..o + 4 * k + 4].try_into().unwrap()))
        .collect();
    o += 4 * nnz;
    let f = |o: usize, m: usize| -> Vec<f64> {
        (0..m)
            .map(|k| f64::from_le_bytes(b[o + 8 * k..o + 8 * k + 8].try_into().unwrap()))
            .collect()
    };
    let values = f(o, nnz);
    o += 8 * nnz;
    let rhs = f(o, n);
    o += 8 * n;
    let x = f(o, n);
    (
        Csr {
            nrows: n,
            ncols: n,
            indptr,
            indices,
            values,
        },
        rhs,
        x,
    )
}

fn t<R>(name: &str, reps: usize, mut f: impl FnMut() -> R) -> R {
    let mut ts = vec![];
    let mut r = None;
    for _ in 0..reps {
        let s = Instant::now();
        r = Some(f());
        ts.push(s.elapsed().as_secs_f64() * 1e3);
    }
    ts.sort_by(|a, b| a.partial_cmp(b).unwrap());
    eprintln!("{name:>24}: {:.3} ms (min {:.3})", ts[reps / 2], ts[0]);
    r.unwrap()
}

#[test]
#[ignore]
fn wedge_profile() {
    let threads: usize = std::env::var("T")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let path = std::env::var("PPE").unwrap_or("/tmp/ppe.bin".into());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (a, b, x0) = load(&path);
        let reps = 50;
        let mut y = vec![0.0; a.nrows];
        t("matvec f64", reps, || a.matvec(&x0, &mut y));
        let amg = t("Amg::new", 5, || Amg::new(&a, &AmgOptions::default()));
        let mut z = vec![0.0; a.nrows];
        t("apply", reps, || amg.apply(&b, &mut z));
        let mut cg = Cg::new(PrecondKind::Amg);
        let mut x = x0.clone();
        let st0 = cg.solve((&a).into(), &b, &mut x, 1e-8, 500);
        let mut v = vec![];
        for _ in 0..30 {
            let mut x = x0.clone();
            let s = Instant::now();
            let st = cg.solve((&a).into(), &b, &mut x, 1e-8, 500);
            v.push(s.elapsed().as_secs_f64() * 1e3);
            assert_eq!(st.iterations, st0.iterations);
        }
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        eprintln!(
            "kept solve: {} it, median {:.2} min {:.2}",
            st0.iterations,
            v[v.len() / 2],
            v[0]
        );
    });
}

#[test]
#[ignore]
fn wedge_options() {
    let threads: usize = std::env::var("T")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let path = std::env::var("PPE").unwrap_or("/tmp/ppe.bin".into());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (a, b, x0) = load(&path);
        let d = AmgOptions::default();
        let configs: Vec<(&str, AmgOptions)> = vec![
            ("default", d.clone()),
            (
                "mult",
                AmgOptions {
                    additive_levels: 0,
                    ..d.clone()
                },
            ),
            (
                "cheb2",
                AmgOptions {
                    smoother: Smoother::Chebyshev(2),
                    ..d.clone()
                },
            ),
            (
                "cheb3",
                AmgOptions {
                    smoother: Smoother::Chebyshev(3),
                    ..d.clone()
                },
            ),
            (
                "theta0.02",
                AmgOptions {
                    strength_threshold: 0.02,
                    ..d.clone()
                },
            ),
            (
                "theta0.1",
                AmgOptions {
                    strength_threshold: 0.1,
                    ..d.clone()
                },
            ),
            (
                "sweeps2",
                AmgOptions {
                    presmooth: 2,
                    postsmooth: 2,
                    ..d.clone()
                },
            ),
            (
                "omega0.9",
                AmgOptions {
                    smoother_omega: 0.9,
                    ..d.clone()
                },
            ),
            (
                "omega0.7",
                AmgOptions {
                    smoother_omega: 0.7,
                    ..d.clone()
                },
            ),
            (
                "coarse100",
                AmgOptions {
                    coarse_size: 100,
                    ..d.clone()
                },
            ),
            (
                "coarse2000",
                AmgOptions {
                    coarse_size: 2000,
                    ..d.clone()
                },
            ),
            (
                "mult",
                AmgOptions {
                    additive_levels: 0,
                    ..d.clone()
                },
            ),
        ];
        let keep: Vec<String> = std::env::var("CONFIGS")
            .unwrap_or("default".into())
            .split(',')
            .map(|s| s.to_string())
            .collect();
        let configs: Vec<_> = configs
            .into_iter()
            .filter(|(n, _)| keep.iter().any(|k| k == n))
            .collect();
        let mut res: Vec<Vec<f64>> = vec![vec![]; configs.len()];
        let mut its = vec![0; configs.len()];
        let mut cgs: Vec<(Cg, Option<Box<dyn Preconditioner>>)> = configs
            .iter()
            .map(|(_, o)| {
                let cg = Cg::new(PrecondKind::Amg);
                (
                    cg,
                    Some(Box::new(Amg::new(&a, o)) as Box<dyn Preconditioner>),
                )
            })
            .collect();
        for _ in 0..10 {
            for (k, (cg, keep)) in cgs.iter_mut().enumerate() {
                if let Some(m) = keep.take() {
                    cg.kept = Some((a.nrows, m));
                }
                let mut x = x0.clone();
                let s = Instant::now();
                let st = cg.solve((&a).into(), &b, &mut x, 1e-8, 500);
                res[k].push(s.elapsed().as_secs_f64() * 1e3);
                its[k] = st.iterations;
                *keep = cg.kept.take().map(|(_, m)| m);
                assert!(keep.is_some());
            }
        }
        for (k, (name, o)) in configs.iter().enumerate() {
            let v = &mut res[k];
            v.sort_by(|a, b| a.partial_cmp(b).unwrap());
            let s = Instant::now();
            let amg = Amg::new(&a, o);
            let setup = s.elapsed().as_secs_f64() * 1e3;
            eprintln!(
                "{name:>12}: {} it, median {:.2} min {:.2}, setup {setup:.1}, levels {:?}",
                its[k],
                v[v.len() / 2],
                v[0],
                amg.level_sizes()
            );
        }
    });
}

fn pcg_trace(a: &Csr, b: &[f64], x0: &[f64], m: &dyn Preconditioner, tol: f64) -> Vec<f64> {
    let n = a.nrows;
    let mut x = x0.to_vec();
    let mut r = vec![0.0; n];
    a.matvec(&x, &mut r);
    for i in 0..n {
        r[i] = b[i] - r[i];
    }
    let bn = norm(b);
    let mut z = vec![0.0; n];
    m.apply(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut q = vec![0.0; n];
    let mut hist = vec![norm(&r) / bn];
    for _ in 0..60 {
        a.matvec(&p, &mut q);
        let alpha = rz / dot(&p, &q);
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        let rn = norm(&r) / bn;
        hist.push(rn);
        if rn < tol {
            break;
        }
        m.apply(&r, &mut z);
        let rz2 = dot(&r, &z);
        let beta = rz2 / rz;
        rz = rz2;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    hist
}

#[test]
#[ignore]
fn wedge_trace() {
    let path = std::env::var("PPE").unwrap_or("/tmp/ppe.bin".into());
    let (a, b, x0) = load(&path);
    let d = AmgOptions::default();
    for (name, o) in [
        ("default", d.clone()),
        (
            "mult",
            AmgOptions {
                additive_levels: 0,
                ..d.clone()
            },
        ),
    ] {
        let amg = Amg::new(&a, &o);
        let h = pcg_trace(&a, &b, &x0, &amg, 1e-12);
        eprintln!(
            "{name}: {}",
            h.iter()
                .map(|v| format!("{v:.1e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        let z0 = vec![0.0; a.nrows];
        let h = pcg_trace(&a, &b, &z0, &amg, 1e-12);
        eprintln!(
            "{name} from 0: {}",
            h.iter()
                .map(|v| format!("{v:.1e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    // row statistics
    let diag = a.diagonal();
    let mut hist = std::collections::BTreeMap::new();
    for i in 0..a.nrows {
        let (c, v) = a.row(i);
        let off: f64 = c
            .iter()
            .zip(v)
            .filter(|(j, _)| **j as usize != i)
            .map(|(_, v)| v.abs())
            .sum();
        let key = if c.len() == 1 {
            "identity".to_string()
        } else if diag[i] > off * (1.0 + 1e-12) {
            "anchored".into()
        } else {
            "balanced".into()
        };
        *hist.entry(key).or_insert(0) += 1;
    }
    eprintln!("rows: {hist:?}");
}

#[test]
#[ignore]
fn guesses() {
    let base = std::env::var("SEQ").unwrap_or("/tmp/ppe_seq".into());
    let s0: usize = std::env::var("S0").unwrap().parse().unwrap();
    // P_{s0}, P_{s0+1}, P_{s0+2} are x0 of s0+1..s0+3; the system of s0+3 is solved.
    let (_, _, p1) = load(&format!("{base}.{}", s0 + 1)); // P_{s0}
    let (_, _, p2) = load(&format!("{base}.{}", s0 + 2)); // P_{s0+1}
    let (a, b, p3) = load(&format!("{base}.{}", s0 + 3)); // P_{s0+2}
    let mut cg = Cg::new(PrecondKind::Amg);
    let mut xs = p3.clone();
    let st = cg.solve((&a).into(), &b, &mut xs, 1e-12, 500);
    eprintln!("exact: {st:?}");
    let bn = norm(&b);
    let res = |x: &[f64]| {
        let mut r = vec![0.0; a.nrows];
        a.matvec(x, &mut r);
        r.iter()
            .zip(&b)
            .map(|(p, q)| (q - p) * (q - p))
            .sum::<f64>()
            .sqrt()
            / bn
    };
    let err = |x: &[f64]| {
        x.iter()
            .zip(&xs)
            .map(|(p, q)| (q - p) * (q - p))
            .sum::<f64>()
            .sqrt()
            / norm(&xs)
    };
    let zero = vec![0.0; a.nrows];
    let lin: Vec<f64> = p3.iter().zip(&p2).map(|(a, b)| 2.0 * a - b).collect();
    let avg: Vec<f64> = p3.iter().zip(&p2).map(|(a, b)| 0.5 * (a + b)).collect();
    let quad: Vec<f64> = p3
        .iter()
        .zip(&p2)
        .zip(&p1)
        .map(|((a, b), c)| 3.0 * a - 3.0 * b + c)
        .collect();
    for (name, x) in [
        ("zero", &zero),
        ("P^n", &p3),
        ("P^n-1", &p2),
        ("P^n-2", &p1),
        ("2P^n-P^n-1", &lin),
        ("avg", &avg),
        ("quad", &quad),
    ] {
        let mut cg = Cg::new(PrecondKind::Amg);
        let mut y = x.clone();
        let st = cg.solve((&a).into(), &b, &mut y, 1e-8, 500);
        eprintln!(
            "{name:>12}: residual {:.3e} error {:.3e} -> {} it",
            res(x),
            err(x),
            st.iterations
        );
    }
}

#[test]
#[ignore]
fn traffic() {
    let path = std::env::var("PPE").unwrap_or("/tmp/ppe.bin".into());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        let (a, _b, x0) = load(&path);
        let v32: Vec<f32> = a.values.iter().map(|&v| v as f32).collect();
        let ip32: Vec<u32> = a.indptr.iter().map(|&p| p as u32).collect();
        // upper triangle (j > i) + diagonal, to count bytes
        let upper: usize = (0..a.nrows)
            .map(|i| a.row(i).0.iter().filter(|&&j| j as usize > i).count())
            .sum();
        eprintln!("n {} nnz {} upper {}", a.nrows, a.nnz(), upper);
        let mut y = vec![0.0; a.nrows];
        use rayon::prelude::*;
        for _ in 0..3 {
            t("f64 values", 50, || a.matvec(&x0, &mut y));
            t("f32 values", 50, || {
                y.par_chunks_mut(ROW_CHUNK).enumerate().for_each(|(c, ys)| {
                    for (k, yi) in ys.iter_mut().enumerate() {
                        let i = c * ROW_CHUNK + k;
                        let (lo, hi) = (ip32[i] as usize, ip32[i + 1] as usize);
                        *yi = sparse_dot(&a.indices[lo..hi], &v32[lo..hi], &x0);
                    }
                })
            });
        }
    });
}

#[inline]
fn dot_unchecked(c: &[u32], v: &[f64], x: &[f64]) -> f64 {
    let mut s = [0.0f64; 2];
    let n = c.len();
    let mut k = 0;
    unsafe {
        while k + 1 < n {
            s[0] += *v.get_unchecked(k) * *x.get_unchecked(*c.get_unchecked(k) as usize);
            s[1] += *v.get_unchecked(k + 1) * *x.get_unchecked(*c.get_unchecked(k + 1) as usize);
            k += 2;
        }
        if k < n {
            s[0] += *v.get_unchecked(k) * *x.get_unchecked(*c.get_unchecked(k) as usize);
        }
    }
    s[0] + s[1]
}

#[test]
#[ignore]
fn unchecked() {
    let path = std::env::var("PPE").unwrap_or("/tmp/ppe.bin".into());
    let threads: usize = std::env::var("T")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let (a, _b, x0) = load(&path);
        let mut y = vec![0.0; a.nrows];
        let mut y2 = vec![0.0; a.nrows];
        use rayon::prelude::*;
        for _ in 0..3 {
            t("checked", 100, || a.matvec(&x0, &mut y));
            t("unchecked", 100, || {
                y2.par_chunks_mut(ROW_CHUNK)
                    .enumerate()
                    .for_each(|(c, ys)| {
                        for (k, yi) in ys.iter_mut().enumerate() {
                            let (cc, vv) = a.row(c * ROW_CHUNK + k);
                            *yi = dot_unchecked(cc, vv, &x0);
                        }
                    })
            });
        }
        assert_eq!(y, y2);
    });
}

fn mv32(a: &Csr, v32: &[f32], x: &[f64], y: &mut [f64]) -> f64 {
    use rayon::prelude::*;
    sum_by_chunks(y.par_chunks_mut(ROW_CHUNK), |base, ys| {
        let mut s = 0.0;
        for (k, yi) in ys.iter_mut().enumerate() {
            let i = base + k;
            let (lo, hi) = (a.indptr[i], a.indptr[i + 1]);
            *yi = sparse_dot(&a.indices[lo..hi], &v32[lo..hi], x);
            s += x[i] * *yi;
        }
        s
    })
}

/// Iterative refinement: outer f64 residual, inner PCG on the f32-valued matrix.
fn refined(
    a: &Csr,
    v32: &[f32],
    b: &[f64],
    x: &mut [f64],
    m: &dyn Preconditioner,
    tol: f64,
    inner: f64,
) -> (usize, usize) {
    let n = a.nrows;
    let bn = norm(b);
    let (mut r, mut z, mut p, mut q, mut d) = (
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
        vec![0.0; n],
    );
    let mut total = 0;
    let mut outer = 0;
    loop {
        a.matvec(x, &mut r);
        for i in 0..n {
            r[i] = b[i] - r[i];
        }
        let rn0 = norm(&r);
        if rn0 / bn <= tol || outer > 10 {
            break;
        }
        outer += 1;
        let target = (inner * rn0).max(0.5 * tol * bn);
        d.iter_mut().for_each(|v| *v = 0.0);
        m.apply(&r, &mut z);
        let mut rz = dot(&r, &z);
        p.copy_from_slice(&z);
        let mut rn = rn0;
        while rn > target && total < 500 {
            let pq = mv32(a, v32, &p, &mut q);
            let alpha = rz / pq;
            for i in 0..n {
                d[i] += alpha * p[i];
                r[i] -= alpha * q[i];
            }
            rn = norm(&r);
            total += 1;
            if rn <= target {
                break;
            }
            m.apply(&r, &mut z);
            let rz2 = dot(&r, &z);
            let beta = rz2 / rz;
            rz = rz2;
            for i in 0..n {
                p[i] = z[i] + beta * p[i];
            }
        }
        for i in 0..n {
            x[i] += d[i];
        }
    }
    (total, outer)
}

#[test]
#[ignore]
fn refinement() {
    for f in [
        "/tmp/ppe.bin",
        "/tmp/ppe_s100.bin",
        "/tmp/ppe_s500.bin",
        "/tmp/ppe_s900.bin",
        "/tmp/ppe_t20.bin",
        "/tmp/ppe_dam.bin",
    ] {
        let (a, b, x0) = load(f);
        let v32: Vec<f32> = a.values.iter().map(|&v| v as f32).collect();
        let amg = Amg::new(&a, &AmgOptions::default());
        let mut cg = Cg::new(PrecondKind::Amg);
        let mut xr = x0.clone();
        let st = cg.solve((&a).into(), &b, &mut xr, 1e-8, 500);
        let mut xe = x0.clone();
        cg.solve((&a).into(), &b, &mut xe, 1e-13, 500);
        let pmax = xe.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let err = |x: &[f64]| {
            x.iter()
                .zip(&xe)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
                / pmax
        };
        let mut line = format!("{f}: cg {} it err {:.1e};", st.iterations, err(&xr));
        for inner in [1e-3, 1e-4, 1e-5] {
            let mut x = x0.clone();
            let (t, o) = refined(&a, &v32, &b, &mut x, &amg, 1e-8, inner);
            let mut r = vec![0.0; a.nrows];
            a.matvec(&x, &mut r);
            let res = r
                .iter()
                .zip(&b)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                .sqrt()
                / norm(&b);
            line += &format!(
                " inner {inner:.0e}: {t} it ({o} outer) res {res:.1e} err {:.1e};",
                err(&x)
            );
        }
        eprintln!("{line}");
    }
}

#[test]
#[ignore]
fn mv_speed() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(
            std::env::var("T")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(2),
        )
        .build()
        .unwrap();
    pool.install(|| {
        let (a, b, _x0) = load(&std::env::var("PPE").unwrap_or("/tmp/ppe.bin".into()));
        let v32: Vec<f32> = a.values.iter().map(|&v| v as f32).collect();
        let mut y = vec![0.0; a.nrows];
        for _ in 0..3 {
            t("matvec_dot f64", 300, || a.matvec_dot(&b, &mut y));
            t("matvec_dot f32 vals", 300, || mv32(&a, &v32, &b, &mut y));
            let x32: Vec<f32> = b.iter().map(|&v| v as f32).collect();
            let mut y32 = vec![0.0f32; a.nrows];
            t("all f32", 300, || {
                use rayon::prelude::*;
                y32.par_chunks_mut(ROW_CHUNK)
                    .enumerate()
                    .for_each(|(c, ys)| {
                        let base = c * ROW_CHUNK;
                        for (k, yi) in ys.iter_mut().enumerate() {
                            let i = base + k;
                            let (lo, hi) = (a.indptr[i], a.indptr[i + 1]);
                            let mut s = 0.0f64;
                            for (j, v) in a.indices[lo..hi].iter().zip(&v32[lo..hi]) {
                                s += (*v as f64) * (x32[*j as usize] as f64);
                            }
                            *yi = s as f32;
                        }
                    })
            });
            let mut r = b.clone();
            t("axpy-ish f64 (r -= a q, norm)", 300, || {
                use rayon::prelude::*;
                r.par_chunks_mut(ROW_CHUNK)
                    .zip(y.par_chunks(ROW_CHUNK))
                    .map(|(r, q)| {
                        let mut s = 0.0;
                        for (r, q) in r.iter_mut().zip(q) {
                            *r -= 1e-9 * q;
                            s += *r * *r;
                        }
                        s
                    })
                    .sum::<f64>()
            });
        }
    });
}

#[test]
#[ignore]
fn p0_pass() {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(
            std::env::var("T")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(2),
        )
        .build()
        .unwrap();
    pool.install(|| {
        let n = 121_698usize;
        let nc = n / 9;
        let mut indptr = vec![0u32];
        let mut idx = vec![];
        let mut val = vec![];
        let mut seed = 12345u64;
        for i in 0..n {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let k = 2 + (seed >> 62) as usize % 2;
            let c = (i / 9).min(nc - 1);
            for t in 0..k {
                idx.push(((c + t * 7) % nc) as u32);
                val.push(0.3f32);
            }
            indptr.push(idx.len() as u32);
        }
        let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
        let inv: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64).cos() * 0.1).collect();
        let xc: Vec<f64> = (0..nc).map(|i| (i as f64).cos()).collect();
        let mut z = vec![0.0; n];
        let omega = 0.6;
        for _ in 0..3 {
            t("current form", 300, || {
                sum_by_chunks(z.par_chunks_mut(ROW_CHUNK), |base, xs| {
                    for (k, xi) in xs.iter_mut().enumerate() {
                        let i = base + k;
                        let (lo, hi) = (indptr[i] as usize, indptr[i + 1] as usize);
                        *xi = omega * inv[i] * b[i] + sparse_dot(&idx[lo..hi], &val[lo..hi], &xc);
                    }
                    chunk_dot(&b[base..base + xs.len()], xs)
                })
            });
            t("zipped slices", 300, || {
                sum_by_chunks(z.par_chunks_mut(ROW_CHUNK), |base, xs| {
                    let m = xs.len();
                    let ptr = &indptr[base..=base + m];
                    let (bb, dd) = (&b[base..base + m], &inv[base..base + m]);
                    let mut s = 0.0;
                    for (((xi, w), bi), di) in xs.iter_mut().zip(ptr.windows(2)).zip(bb).zip(dd) {
                        let (lo, hi) = (w[0] as usize, w[1] as usize);
                        let mut acc = omega * di * bi;
                        for (j, v) in idx[lo..hi].iter().zip(&val[lo..hi]) {
                            acc += f64::from(*v) * xc[*j as usize];
                        }
                        *xi = acc;
                        s += bi * acc;
                    }
                    s
                })
            });
        }
    });
}

#[test]
#[ignore]
fn mv_forms() {
    use rayon::prelude::*;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(
            std::env::var("T")
                .ok()
                .and_then(|s| s.parse().ok())
                .unwrap_or(2),
        )
        .build()
        .unwrap();
    pool.install(|| {
        let (a, b, _x0) = load("/tmp/ppe.bin");
        let mut y = vec![0.0; a.nrows];
        let mut y2 = vec![0.0; a.nrows];
        for _ in 0..3 {
            let s1 = t("matvec_dot current", 300, || a.matvec_dot(&b, &mut y));
            let s2 = t("matvec_dot windows", 300, || {
                sum_by_chunks(y2.par_chunks_mut(ROW_CHUNK), |base, ys| {
                    let m = ys.len();
                    let ptr = &a.indptr[base..=base + m];
                    for (yi, w) in ys.iter_mut().zip(ptr.windows(2)) {
                        *yi = sparse_dot(&a.indices[w[0]..w[1]], &a.values[w[0]..w[1]], &b);
                    }
                    chunk_dot(&b[base..base + m], ys)
                })
            });
            assert_eq!(s1.to_bits(), s2.to_bits());
            assert_eq!(y, y2);
        }
    });
}

#[test]
#[ignore]
fn error_field() {
    let path = std::env::var("PPE").unwrap_or("/tmp/late.bin".into());
    let (a, b, x0) = load(&path);
    let amg = Amg::new(&a, &AmgOptions::default());
    let mut cg = Cg::new(PrecondKind::Amg);
    let mut xe = x0.clone();
    let st = cg.solve((&a).into(), &b, &mut xe, 1e-13, 500);
    eprintln!("exact: {} it", st.iterations);
    let h = pcg_trace(&a, &b, &x0, &amg, 1e-12);
    eprintln!(
        "trace: {}",
        h.iter()
            .map(|v| format!("{v:.1e}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    use std::io::Write;
    let mut f = std::io::BufWriter::new(std::fs::File::create(format!("{path}.err")).unwrap());
    for k in [0usize, 5, 10, 20] {
        let mut x = x0.clone();
        let mut cg = Cg::new(PrecondKind::Amg);
        if k > 0 {
            cg.solve((&a).into(), &b, &mut x, 1e-30, k);
        }
        for i in 0..a.nrows {
            f.write_all(&(x[i] - xe[i]).to_le_bytes()).unwrap();
        }
    }
    for v in &xe {
        f.write_all(&v.to_le_bytes()).unwrap();
    }
}

#[test]
#[ignore]
fn additive_levels_scan() {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| {
        for f in [
            "/tmp/ppe.bin",
            "/tmp/late.bin",
            "/tmp/ppe_s900.bin",
            "/tmp/ppe_s500.bin",
        ] {
            let (a, b, x0) = load(f);
            let mut line = format!("{f}:");
            for (name, o) in [
                ("add2", AmgOptions::default()),
                (
                    "add1",
                    AmgOptions {
                        additive_levels: 1,
                        ..AmgOptions::default()
                    },
                ),
                (
                    "add2 w1.0",
                    AmgOptions {
                        additive_weight: 1.0,
                        ..AmgOptions::default()
                    },
                ),
                (
                    "add2 w1.4",
                    AmgOptions {
                        additive_weight: 1.4,
                        ..AmgOptions::default()
                    },
                ),
                (
                    "add2 c100",
                    AmgOptions {
                        coarse_size: 100,
                        ..AmgOptions::default()
                    },
                ),
                (
                    "add2 c1500",
                    AmgOptions {
                        coarse_size: 1500,
                        ..AmgOptions::default()
                    },
                ),
            ] {
                let s = Instant::now();
                let amg = Amg::new(&a, &o);
                let setup = s.elapsed().as_secs_f64() * 1e3;
                let mut cg = Cg::new(PrecondKind::Amg);
                let mut ts = vec![];
                let mut its = 0;
                let mut keep: Option<Box<dyn Preconditioner>> = Some(Box::new(amg));
                for _ in 0..7 {
                    cg.kept = Some((a.nrows, keep.take().unwrap()));
                    let mut x = x0.clone();
                    let s = Instant::now();
                    let st = cg.solve((&a).into(), &b, &mut x, 1e-8, 500);
                    ts.push(s.elapsed().as_secs_f64() * 1e3);
                    its = st.iterations;
                    keep = cg.kept.take().map(|(_, m)| m);
                    if keep.is_none() {
                        keep = Some(Box::new(Amg::new(&a, &o)));
                    }
                }
                ts.sort_by(|a, b| a.partial_cmp(b).unwrap());
                line += &format!(" {name} {its} it {:.1} ms (setup {setup:.0});", ts[3]);
            }
            eprintln!("{line}");
        }
    });
}

/// CG's Lanczos coefficients: eigenvalue bounds of M⁻¹A.
fn cg_lanczos(a: &Csr, b: &[f64], m: &dyn Preconditioner, iters: usize) -> (Vec<f64>, Vec<f64>) {
    let n = a.nrows;
    let mut x = vec![0.0; n];
    let mut r = b.to_vec();
    let mut z = vec![0.0; n];
    m.apply(&r, &mut z);
    let mut p = z.clone();
    let mut rz = dot(&r, &z);
    let mut q = vec![0.0; n];
    let (mut al, mut be) = (vec![], vec![]);
    for _ in 0..iters {
        a.matvec(&p, &mut q);
        let alpha = rz / dot(&p, &q);
        for i in 0..n {
            x[i] += alpha * p[i];
            r[i] -= alpha * q[i];
        }
        m.apply(&r, &mut z);
        let rz2 = dot(&r, &z);
        let beta = rz2 / rz;
        rz = rz2;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
        al.push(alpha);
        be.push(beta);
    }
    (al, be)
}

#[test]
#[ignore]
fn spectrum() {
    for f in ["/tmp/ppe.bin", "/tmp/late.bin"] {
        let (a, b, _x0) = load(f);
        let amg = Amg::new(&a, &AmgOptions::default());
        let (al, be) = cg_lanczos(&a, &b, &amg, 40);
        eprintln!(
            "LZ {f} {}",
            al.iter()
                .chain(be.iter())
                .map(|v| format!("{v:e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        let mult = Amg::new(
            &a,
            &AmgOptions {
                additive_levels: 0,
                ..AmgOptions::default()
            },
        );
        let (al, be) = cg_lanczos(&a, &b, &mult, 30);
        eprintln!(
            "LZM {f} {}",
            al.iter()
                .chain(be.iter())
                .map(|v| format!("{v:e}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
}

#[test]
#[ignore]
fn theta_scan() {
    for f in ["/tmp/ppe.bin", "/tmp/late.bin"] {
        let (a, b, x0) = load(f);
        let mut line = format!("{f}:");
        for th in [0.0, 0.02, 0.05, 0.1, 0.2, 0.3] {
            let amg = Amg::new(
                &a,
                &AmgOptions {
                    strength_threshold: th,
                    ..AmgOptions::default()
                },
            );
            let h = pcg_trace(&a, &b, &x0, &amg, 1e-8);
            line += &format!(" th {th}: {} it {:?};", h.len() - 1, amg.level_sizes());
        }
        eprintln!("{line}");
    }
}

/// The system with its free-neighbour weights rounded to f32, the diagonal adjusted by the
/// same amounts (row sums of interior rows stay zero).
fn rounded(a: &Csr) -> Csr {
    let mut r = a.clone();
    for i in 0..a.nrows {
        let (lo, hi) = (a.indptr[i], a.indptr[i + 1]);
        let mut dd = 0.0;
        let mut di = None;
        for k in lo..hi {
            if a.indices[k] as usize == i {
                di = Some(k);
            } else {
                let v = a.values[k];
                let v32 = v as f32 as f64;
                r.values[k] = v32;
                dd += v32 - v; // off-diagonals are -w: diag changes by -(v32 - v)
            }
        }
        if let Some(k) = di {
            r.values[k] -= dd;
            // diagonal first
            r.values.swap(lo, k);
            r.indices.swap(lo, k);
        }
    }
    r
}

#[test]
#[ignore]
fn rounded_weights() {
    for f in ["/tmp/ppe.bin", "/tmp/ppe_s100.bin", "/tmp/ppe_s500.bin", "/tmp/ppe_s900.bin", "/tmp/late.bin", "/tmp/ppe_dam.bin"] {
        let (a, b, x0) = load(f);
        let ar = rounded(&a);
        let solve = |m: &Csr, tol: f64| {
            let mut cg = Cg::new(PrecondKind::Amg);
            let mut x = x0.clone();
            let st = cg.solve(m.into(), &b, &mut x, tol, 2000);
            (x, st.iterations)
        };
        let (xe, _) = solve(&a, 1e-13);
        let (x8, i8) = solve(&a, 1e-8);
        let (xre, _) = solve(&ar, 1e-13);
        let (xr8, ir8) = solve(&ar, 1e-8);
        let pmax = xe.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let md = |u: &[f64], v: &[f64]| u.iter().zip(v).fold(0.0f64, |m, (p, q)| m.max((p - q).abs())) / pmax;
        // residual of the rounded system's exact solution in the f64 system
        let mut y = vec![0.0; b.len()];
        a.matvec(&xre, &mut y);
        let res: f64 = y.iter().zip(&b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>().sqrt() / b.iter().map(|q| q * q).sum::<f64>().sqrt();
        eprintln!("{f}: it f64 {i8} rounded {ir8}; |x8-xe| {:.3e}, |xre-xe| {:.3e}, |xr8-xe| {:.3e}; rounded exact in f64 system: rel res {:.3e}", md(&x8, &xe), md(&xre, &xe), md(&xr8, &xe), res);
    }
}

#[test]
#[ignore]
fn narrow_speed() {
    let (a, b, x0) = load(&std::env::var("PPE").unwrap_or("/tmp/ppe.bin".into()));
    let ar = rounded(&a);
    let mut nv = NarrowValues::default();
    assert!(nv.assign(&ar));
    assert!(!nv.assign(&a));
    assert!(nv.assign(&ar));
    let mut y = vec![0.0; a.nrows];
    let mut y2 = vec![0.0; a.nrows];
    let d1 = ar.matvec_dot(&b, &mut y);
    let d2 = nv.matvec_dot(&ar, &b, &mut y2);
    assert_eq!(d1.to_bits(), d2.to_bits());
    assert!(y.iter().zip(&y2).all(|(p, q)| p.to_bits() == q.to_bits()));
    for _ in 0..3 {
        t("wide matvec_dot", 200, || ar.matvec_dot(&b, &mut y));
        t("narrow matvec_dot", 200, || nv.matvec_dot(&ar, &b, &mut y2));
        t("assign", 50, || nv.assign(&ar));
        let solve = |m: &Csr| {
            let mut cg = Cg::new(PrecondKind::Amg);
            let mut x = x0.clone();
            cg.solve(m.into(), &b, &mut x, 1e-8, 2000);
            let s = Instant::now();
            let mut x = x0.clone();
            let st = cg.solve(m.into(), &b, &mut x, 1e-8, 2000);
            (st.iterations, s.elapsed().as_secs_f64() * 1e3, st.precond_seconds * 1e3)
        };
        eprintln!("solve wide-valued {:?}, narrow {:?}", solve(&a), solve(&ar));
    }
}


#[test]
#[ignore]
fn offsets_speed() {
    use rayon::prelude::*;
    let (a, b, _x0) = load(&std::env::var("PPE").unwrap_or("/tmp/ppe.bin".into()));
    let ar = rounded(&a);
    let mut nv = NarrowValues::default();
    assert!(nv.assign(&ar));
    let n = ar.nrows;
    let first: Vec<f64> = (0..n).map(|i| ar.values[ar.indptr[i]]).collect();
    let rest: Vec<f32> = ar.values.iter().map(|v| *v as f32).collect();
    let offs: Vec<i16> = (0..n).flat_map(|i| (ar.indptr[i]..ar.indptr[i+1]).map(move |k| (k, i))).map(|(k, i)| (ar.indices[k] as i64 - i as i64) as i16).collect();
    let ptr32: Vec<u32> = ar.indptr.iter().map(|&p| p as u32).collect();
    let row = |i: usize, x: &[f64]| -> f64 {
        let (lo, hi) = (ptr32[i] as usize, ptr32[i + 1] as usize);
        let o = &offs[lo..hi];
        let v = &rest[lo + 1..hi];
        let at = |d: i16| (i as isize + d as isize) as usize;
        let mut s = [0.0 + first[i] * x[at(o[0])], 0.0];
        let (cc, vc) = (o[1..].chunks_exact(2), v.chunks_exact(2));
        let (cr, vr) = (cc.remainder(), vc.remainder());
        for (c2, v2) in cc.zip(vc) {
            s[1] += f64::from(v2[0]) * x[at(c2[0])];
            s[0] += f64::from(v2[1]) * x[at(c2[1])];
        }
        if let (Some(j), Some(a)) = (cr.first(), vr.first()) {
            s[1] += f64::from(*a) * x[at(*j)];
        }
        s[0] + s[1]
    };
    let mv = |x: &[f64], y: &mut [f64]| -> f64 {
        sum_by_chunks(y.par_chunks_mut(ROW_CHUNK), |base, ys| {
            let mut s = 0.0;
            for (k, yi) in ys.iter_mut().enumerate() {
                *yi = row(base + k, x);
                s += x[base + k] * *yi;
            }
            s
        })
    };
    let (mut y1, mut y2) = (vec![0.0; n], vec![0.0; n]);
    let d1 = nv.matvec_dot(&ar, &b, &mut y1);
    let d2 = mv(&b, &mut y2);
    assert_eq!(d1.to_bits(), d2.to_bits());
    for _ in 0..3 {
        t("wide", 200, || ar.matvec_dot(&b, &mut y1));
        t("narrow u32 cols", 200, || nv.matvec_dot(&ar, &b, &mut y1));
        t("narrow i16 offsets", 200, || mv(&b, &mut y2));
    }
}
