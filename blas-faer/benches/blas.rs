//! Speed of the routines Clarabel calls at every interior-point iteration,
//! at the size of a 30×30 PSD block, with the argument combinations Clarabel
//! passes (workspace sized by a prior query, as Clarabel does). nalgebra's
//! dense equivalents run alongside for scale. With
//! `--no-default-features --features system-openblas` the same symbols come
//! from the system OpenBLAS instead, for comparison.
//!
//! `cargo bench -p blas-faer --bench blas`

#![allow(missing_docs)]

use core::ffi::{c_char, c_int};
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;

use blas_faer as _;

extern "C" {
    fn dgemm_(
        transa: *const c_char,
        transb: *const c_char,
        m: *const c_int,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        b: *const f64,
        ldb: *const c_int,
        beta: *const f64,
        c: *mut f64,
        ldc: *const c_int,
    );
    fn dsyrk_(
        uplo: *const c_char,
        trans: *const c_char,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        beta: *const f64,
        c: *mut f64,
        ldc: *const c_int,
    );
    fn dpotrf_(
        uplo: *const c_char,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        info: *mut c_int,
    );
    fn dsyevr_(
        jobz: *const c_char,
        range: *const c_char,
        uplo: *const c_char,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        vl: *const f64,
        vu: *const f64,
        il: *const c_int,
        iu: *const c_int,
        abstol: *const f64,
        m: *mut c_int,
        w: *mut f64,
        z: *mut f64,
        ldz: *const c_int,
        isuppz: *mut c_int,
        work: *mut f64,
        lwork: *const c_int,
        iwork: *mut c_int,
        liwork: *const c_int,
        info: *mut c_int,
    );
    fn dgesdd_(
        jobz: *const c_char,
        m: *const c_int,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        s: *mut f64,
        u: *mut f64,
        ldu: *const c_int,
        vt: *mut f64,
        ldvt: *const c_int,
        work: *mut f64,
        lwork: *const c_int,
        iwork: *mut c_int,
        info: *mut c_int,
    );
}

const N: usize = 30;

fn ch(c: u8) -> c_char {
    c as c_char
}

/// Deterministic test matrices: a general one and a symmetric positive
/// definite one (column-major).
fn matrices() -> (Vec<f64>, Vec<f64>) {
    let g: Vec<f64> = (0..N * N)
        .map(|k| ((k * 7919 % 1013) as f64 / 1013.0) - 0.5)
        .collect();
    let gm = DMatrix::from_column_slice(N, N, &g);
    let spd = &gm * gm.transpose() + DMatrix::identity(N, N) * N as f64;
    (g, spd.as_slice().to_vec())
}

fn bench(c: &mut Criterion) {
    let (g, spd) = matrices();
    let n = N as i32;
    let mut out = vec![0.0; N * N];

    c.bench_function("dgemm 30x30 (N,T)", |b| {
        b.iter(|| unsafe {
            dgemm_(
                &ch(b'N'),
                &ch(b'T'),
                &n,
                &n,
                &n,
                &1.0,
                black_box(g.as_ptr()),
                &n,
                g.as_ptr(),
                &n,
                &0.0,
                out.as_mut_ptr(),
                &n,
            )
        })
    });
    c.bench_function("dsyrk 30x30 (U,T)", |b| {
        b.iter(|| unsafe {
            dsyrk_(
                &ch(b'U'),
                &ch(b'T'),
                &n,
                &n,
                &1.0,
                black_box(g.as_ptr()),
                &n,
                &0.0,
                out.as_mut_ptr(),
                &n,
            )
        })
    });
    c.bench_function("dpotrf 30x30 (L)", |b| {
        b.iter(|| {
            out.copy_from_slice(&spd);
            let mut info = 0;
            unsafe { dpotrf_(&ch(b'L'), &n, out.as_mut_ptr(), &n, &mut info) };
            assert_eq!(info, 0);
        })
    });

    // dsyevr as Clarabel calls it: jobz = V, range = A, uplo = U
    let (mut w, mut z, mut isuppz) = (vec![0.0; N], vec![0.0; N * N], vec![0 as c_int; 2 * N]);
    let (mut work, mut iwork) = (vec![0.0; 1], vec![0 as c_int; 1]);
    let (mut m, mut info) = (0, 0);
    unsafe {
        dsyevr_(
            &ch(b'V'),
            &ch(b'A'),
            &ch(b'U'),
            &n,
            out.as_mut_ptr(),
            &n,
            &0.0,
            &0.0,
            &0,
            &0,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &n,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &-1,
            iwork.as_mut_ptr(),
            &-1,
            &mut info,
        );
    }
    work.resize(work[0] as usize, 0.0);
    iwork.resize(iwork[0] as usize, 0);
    for &jobz in b"VN" {
        let name = format!("dsyevr 30x30 (jobz {}, A, U)", jobz as char);
        c.bench_function(&name, |b| {
            b.iter(|| {
                out.copy_from_slice(&spd);
                unsafe {
                    dsyevr_(
                        &ch(jobz),
                        &ch(b'A'),
                        &ch(b'U'),
                        &n,
                        out.as_mut_ptr(),
                        &n,
                        &0.0,
                        &0.0,
                        &0,
                        &0,
                        &-1.0,
                        &mut m,
                        w.as_mut_ptr(),
                        z.as_mut_ptr(),
                        &n,
                        isuppz.as_mut_ptr(),
                        work.as_mut_ptr(),
                        &(work.len() as i32),
                        iwork.as_mut_ptr(),
                        &(iwork.len() as i32),
                        &mut info,
                    );
                }
                assert_eq!(info, 0);
            })
        });
    }

    // dgesdd as Clarabel calls it: jobz = S
    let (mut s, mut u, mut vt) = (vec![0.0; N], vec![0.0; N * N], vec![0.0; N * N]);
    let mut swork = vec![0.0; 1];
    let mut siwork = vec![0 as c_int; 8 * N];
    unsafe {
        dgesdd_(
            &ch(b'S'),
            &n,
            &n,
            out.as_mut_ptr(),
            &n,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &n,
            vt.as_mut_ptr(),
            &n,
            swork.as_mut_ptr(),
            &-1,
            siwork.as_mut_ptr(),
            &mut info,
        );
    }
    swork.resize(swork[0] as usize, 0.0);
    c.bench_function("dgesdd 30x30 (S)", |b| {
        b.iter(|| {
            out.copy_from_slice(&g);
            unsafe {
                dgesdd_(
                    &ch(b'S'),
                    &n,
                    &n,
                    out.as_mut_ptr(),
                    &n,
                    s.as_mut_ptr(),
                    u.as_mut_ptr(),
                    &n,
                    vt.as_mut_ptr(),
                    &n,
                    swork.as_mut_ptr(),
                    &(swork.len() as i32),
                    siwork.as_mut_ptr(),
                    &mut info,
                );
            }
            assert_eq!(info, 0);
        })
    });

    // nalgebra equivalents, for scale
    let gm = DMatrix::from_column_slice(N, N, &g);
    let sm = DMatrix::from_column_slice(N, N, &spd);
    let mut om = DMatrix::zeros(N, N);
    c.bench_function("nalgebra gemm 30x30 (N,T)", |b| {
        b.iter(|| om.gemm(1.0, black_box(&gm), &gm.transpose(), 0.0))
    });
    c.bench_function("nalgebra cholesky 30x30", |b| {
        b.iter(|| black_box(sm.clone().cholesky()))
    });
    c.bench_function("nalgebra symmetric_eigen 30x30", |b| {
        b.iter(|| black_box(sm.clone().symmetric_eigen()))
    });
    c.bench_function("nalgebra svd 30x30", |b| {
        b.iter(|| black_box(gm.clone().svd(true, true)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
