//! BLAS routines (`?gemm`, `?syrk`, `?syr2k`, `?gemv`, `?symv`) against
//! nalgebra products, for several shapes, padded leading dimensions, both
//! triangles and all transposes; `beta = 0` must not read the output and
//! `alpha = 0` must not read the inputs.

mod common;

use common::*;
use nalgebra::DMatrix;

fn op(a: &DMatrix<f64>, t: u8) -> DMatrix<f64> {
    if t == b'N' {
        a.clone()
    } else {
        a.transpose()
    }
}

/// Calls dgemm_ on padded arrays and returns C.
#[allow(clippy::too_many_arguments)]
fn run_dgemm(
    ta: u8,
    tb: u8,
    a: &Cm,
    b: &Cm,
    c: &mut Cm,
    m: usize,
    n: usize,
    k: usize,
    alpha: f64,
    beta: f64,
) {
    let (m, n, k) = (m as i32, n as i32, k as i32);
    unsafe {
        dgemm_(
            &ch(ta),
            &ch(tb),
            &m,
            &n,
            &k,
            &alpha,
            a.ptr(),
            &a.ld_i(),
            b.ptr(),
            &b.ld_i(),
            &beta,
            c.mptr(),
            &c.ld_i(),
        );
    }
}

#[test]
fn dgemm_matches_nalgebra() {
    let mut r = rng(1);
    let shapes = [
        (1, 1, 1),
        (3, 5, 2),
        (7, 4, 6),
        (2, 9, 1),
        (30, 30, 30),
        (17, 23, 45),
    ];
    for &(m, n, k) in &shapes {
        for &ta in b"NTC" {
            for &tb in b"NTtc" {
                for &(alpha, beta) in &[(1.0, 0.0), (-0.7, 1.0), (2.0, 0.5), (1.0, -1.0)] {
                    let (ar, ac) = if ta == b'N' { (m, k) } else { (k, m) };
                    let (br, bc) = if tb == b'N' { (k, n) } else { (n, k) };
                    let a = Cm::random(ar, ac, ar + 3, &mut r);
                    let b = Cm::random(br, bc, br + 1, &mut r);
                    let c0 = Cm::random(m, n, m + 2, &mut r);
                    let mut c = c0.clone();
                    if beta == 0.0 {
                        // must not be read
                        for j in 0..n {
                            for i in 0..m {
                                c.set(i, j, f64::NAN);
                            }
                        }
                    }
                    run_dgemm(ta, tb, &a, &b, &mut c, m, n, k, alpha, beta);
                    let want = op(&a.to_na(), ta.to_ascii_uppercase())
                        * op(&b.to_na(), tb.to_ascii_uppercase())
                        * alpha
                        + c0.to_na() * beta;
                    assert_close(
                        &c.to_na(),
                        &want,
                        1e-13,
                        &format!("dgemm {m}x{n}x{k} {ta}{tb}"),
                    );
                    assert!(c.padding_intact());
                }
            }
        }
    }
}

#[test]
fn dgemm_alpha_zero_does_not_read_inputs_and_k_zero_scales() {
    let mut r = rng(2);
    let (m, n, k) = (4, 3, 5);
    let a = Cm::filled(m, k, m, f64::NAN);
    let b = Cm::filled(k, n, k, f64::NAN);
    let c0 = Cm::random(m, n, m, &mut r);
    let mut c = c0.clone();
    run_dgemm(b'N', b'N', &a, &b, &mut c, m, n, k, 0.0, 0.5);
    assert_close(&c.to_na(), &(c0.to_na() * 0.5), 0.0, "alpha=0");
    // reference BLAS: alpha = 0, beta = 0 stores zeros without reading A, B
    // (OpenBLAS 0.3.21 computes 0·(A·B) here and propagates the NaN)
    if cfg!(all(
        feature = "faer-provider",
        not(feature = "system-openblas")
    )) {
        let mut c = c0.clone();
        run_dgemm(b'N', b'N', &a, &b, &mut c, m, n, k, 0.0, 0.0);
        assert_eq!(c.to_na(), DMatrix::zeros(m, n));
    }
    // k = 0: C = beta·C
    let mut c = c0.clone();
    run_dgemm(b'N', b'N', &a, &b, &mut c, m, n, 0, 1.0, 2.0);
    assert_close(&c.to_na(), &(c0.to_na() * 2.0), 0.0, "k=0");
}

#[test]
fn sgemm_matches_dgemm() {
    let mut r = rng(3);
    let (m, n, k) = (6, 5, 7);
    let a = Cm::random(k, m, k + 1, &mut r);
    let b = Cm::random(k, n, k, &mut r);
    let c0 = Cm::random(m, n, m, &mut r);
    let (af, bf, mut cf) = (a.to_f32(), b.to_f32(), c0.to_f32());
    let (mi, ni, ki) = (m as i32, n as i32, k as i32);
    unsafe {
        sgemm_(
            &ch(b'T'),
            &ch(b'N'),
            &mi,
            &ni,
            &ki,
            &1.5,
            af.as_ptr(),
            &a.ld_i(),
            bf.as_ptr(),
            &b.ld_i(),
            &0.25,
            cf.as_mut_ptr(),
            &c0.ld_i(),
        );
    }
    let want = a.to_na().transpose() * b.to_na() * 1.5 + c0.to_na() * 0.25;
    let got = DMatrix::from_fn(m, n, |i, j| cf[i + j * m] as f64);
    assert_close(&got, &want, 1e-5, "sgemm");
}

/// Checks a symmetric-update result: the `uplo` triangle equals `want`,
/// the other strict triangle and the padding are untouched.
#[track_caller]
fn check_tri(c: &Cm, c0: &Cm, want: &DMatrix<f64>, upper: bool, tol: f64, what: &str) {
    let n = c.rows;
    let got = DMatrix::from_fn(n, n, |i, j| {
        if in_tri(i, j, upper) {
            c.get(i, j)
        } else {
            0.0
        }
    });
    let exp = DMatrix::from_fn(n, n, |i, j| {
        if in_tri(i, j, upper) {
            want[(i, j)]
        } else {
            0.0
        }
    });
    assert_close(&got, &exp, tol, what);
    for j in 0..n {
        for i in 0..n {
            if !in_tri(i, j, upper) {
                assert_eq!(
                    c.get(i, j).to_bits(),
                    c0.get(i, j).to_bits(),
                    "{what}: ({i},{j}) touched"
                );
            }
        }
    }
    assert!(c.padding_intact(), "{what}: padding touched");
}

#[test]
fn dsyrk_matches_nalgebra() {
    let mut r = rng(4);
    for &(n, k) in &[(1, 1), (2, 3), (5, 1), (6, 9), (30, 30), (13, 4)] {
        for &uplo in b"UL" {
            for &t in b"NTC" {
                for &(alpha, beta) in &[(1.0, 0.0), (-0.5, 1.0), (2.0, 0.3)] {
                    let (ar, ac) = if t == b'N' { (n, k) } else { (k, n) };
                    let a = Cm::random(ar, ac, ar + 2, &mut r);
                    let mut c0 = Cm::random(n, n, n + 1, &mut r);
                    let upper = uplo == b'U';
                    // the other triangle holds NaN: never read, never written
                    for j in 0..n {
                        for i in 0..n {
                            if !in_tri(i, j, upper) {
                                c0.set(i, j, f64::NAN);
                            }
                        }
                    }
                    let mut c = c0.clone();
                    if beta == 0.0 {
                        // the owned triangle must not be read either
                        for j in 0..n {
                            for i in 0..n {
                                if in_tri(i, j, upper) {
                                    c.set(i, j, f64::NAN);
                                }
                            }
                        }
                    }
                    let (ni, ki) = (n as i32, k as i32);
                    unsafe {
                        dsyrk_(
                            &ch(uplo),
                            &ch(t),
                            &ni,
                            &ki,
                            &alpha,
                            a.ptr(),
                            &a.ld_i(),
                            &beta,
                            c.mptr(),
                            &c.ld_i(),
                        );
                    }
                    let an = a.to_na();
                    let prod = if t == b'N' {
                        &an * an.transpose()
                    } else {
                        an.transpose() * &an
                    };
                    let c0n = DMatrix::from_fn(n, n, |i, j| {
                        if in_tri(i, j, upper) {
                            c0.get(i, j)
                        } else {
                            0.0
                        }
                    });
                    let want = prod * alpha + c0n * beta;
                    check_tri(
                        &c,
                        &c0,
                        &want,
                        upper,
                        1e-13,
                        &format!("dsyrk n={n} k={k} {uplo}{t}"),
                    );
                }
            }
        }
    }
}

#[test]
fn dsyr2k_matches_nalgebra() {
    let mut r = rng(5);
    for &(n, k) in &[(1, 1), (3, 2), (6, 6), (30, 30), (9, 14)] {
        for &uplo in b"UL" {
            for &t in b"NT" {
                for &(alpha, beta) in &[(0.5, 0.0), (1.0, 1.0), (-2.0, 0.7)] {
                    let (ar, ac) = if t == b'N' { (n, k) } else { (k, n) };
                    let a = Cm::random(ar, ac, ar + 1, &mut r);
                    let b = Cm::random(ar, ac, ar + 4, &mut r);
                    let c0 = Cm::random(n, n, n + 2, &mut r);
                    let mut c = c0.clone();
                    let upper = uplo == b'U';
                    if beta == 0.0 {
                        for j in 0..n {
                            for i in 0..n {
                                if in_tri(i, j, upper) {
                                    c.set(i, j, f64::NAN);
                                }
                            }
                        }
                    }
                    let (ni, ki) = (n as i32, k as i32);
                    unsafe {
                        dsyr2k_(
                            &ch(uplo),
                            &ch(t),
                            &ni,
                            &ki,
                            &alpha,
                            a.ptr(),
                            &a.ld_i(),
                            b.ptr(),
                            &b.ld_i(),
                            &beta,
                            c.mptr(),
                            &c.ld_i(),
                        );
                    }
                    let (an, bn) = (a.to_na(), b.to_na());
                    let prod = if t == b'N' {
                        &an * bn.transpose() + &bn * an.transpose()
                    } else {
                        an.transpose() * &bn + bn.transpose() * &an
                    };
                    let want = prod * alpha + c0.to_na() * beta;
                    check_tri(
                        &c,
                        &c0,
                        &want,
                        upper,
                        1e-13,
                        &format!("dsyr2k n={n} k={k} {uplo}{t}"),
                    );
                }
            }
        }
    }
}

#[test]
fn ssyrk_and_ssyr2k_match_f64() {
    let mut r = rng(6);
    let (n, k) = (7, 5);
    let a = Cm::random(n, k, n, &mut r);
    let b = Cm::random(n, k, n, &mut r);
    let (af, bf) = (a.to_f32(), b.to_f32());
    let mut c1 = vec![0f32; n * n];
    let mut c2 = vec![0f32; n * n];
    let (ni, ki) = (n as i32, k as i32);
    unsafe {
        ssyrk_(
            &ch(b'L'),
            &ch(b'N'),
            &ni,
            &ki,
            &1.0,
            af.as_ptr(),
            &ni,
            &0.0,
            c1.as_mut_ptr(),
            &ni,
        );
        ssyr2k_(
            &ch(b'U'),
            &ch(b'N'),
            &ni,
            &ki,
            &1.0,
            af.as_ptr(),
            &ni,
            bf.as_ptr(),
            &ni,
            &0.0,
            c2.as_mut_ptr(),
            &ni,
        );
    }
    let (an, bn) = (a.to_na(), b.to_na());
    let w1 = &an * an.transpose();
    let w2 = &an * bn.transpose() + &bn * an.transpose();
    for j in 0..n {
        for i in 0..n {
            if i >= j {
                assert!((c1[i + j * n] as f64 - w1[(i, j)]).abs() < 1e-5);
            }
            if i <= j {
                assert!((c2[i + j * n] as f64 - w2[(i, j)]).abs() < 1e-5);
            }
        }
    }
}

/// Strided vector helpers: logical element i of a BLAS vector.
fn strided(v: &[f64], len: usize, inc: i32) -> Vec<f64> {
    (0..len)
        .map(|i| {
            let off = if inc > 0 {
                i * inc as usize
            } else {
                (len - 1 - i) * (-inc) as usize
            };
            v[off]
        })
        .collect()
}

fn strided_storage(x: &[f64], inc: i32) -> Vec<f64> {
    let len = x.len();
    let step = inc.unsigned_abs() as usize;
    let mut v = vec![PAD; 1 + (len.max(1) - 1) * step];
    for (i, &xi) in x.iter().enumerate() {
        let off = if inc > 0 {
            i * step
        } else {
            (len - 1 - i) * step
        };
        v[off] = xi;
    }
    v
}

#[test]
fn dgemv_matches_nalgebra() {
    let mut r = rng(7);
    for &(m, n) in &[(1, 1), (4, 3), (3, 7), (30, 30), (25, 8)] {
        for &t in b"NT" {
            for &(incx, incy) in &[(1, 1), (2, 3), (-1, 1), (1, -2), (-3, -1)] {
                for &(alpha, beta) in &[(1.0, 0.0), (0.5, 1.0), (-1.0, 2.0)] {
                    let a = Cm::random(m, n, m + 1, &mut r);
                    let (lx, ly) = if t == b'N' { (n, m) } else { (m, n) };
                    let x = Cm::random(lx, 1, lx, &mut r).data;
                    let y0 = Cm::random(ly, 1, ly, &mut r).data;
                    let xs = strided_storage(&x, incx);
                    let mut ys = strided_storage(&y0, incy);
                    if beta == 0.0 {
                        ys = strided_storage(&vec![f64::NAN; ly], incy);
                    }
                    let (mi, ni) = (m as i32, n as i32);
                    unsafe {
                        dgemv_(
                            &ch(t),
                            &mi,
                            &ni,
                            &alpha,
                            a.ptr(),
                            &a.ld_i(),
                            xs.as_ptr(),
                            &incx,
                            &beta,
                            ys.as_mut_ptr(),
                            &incy,
                        );
                    }
                    let got = DMatrix::from_vec(ly, 1, strided(&ys, ly, incy));
                    let want = op(&a.to_na(), t) * DMatrix::from_vec(lx, 1, x.clone()) * alpha
                        + DMatrix::from_vec(ly, 1, y0.clone()) * beta;
                    assert_close(
                        &got,
                        &want,
                        1e-13,
                        &format!("dgemv {m}x{n} {t} inc {incx},{incy}"),
                    );
                    // gaps between strided elements untouched
                    let step = incy.unsigned_abs() as usize;
                    for (i, v) in ys.iter().enumerate() {
                        if i % step != 0 {
                            assert_eq!(*v, PAD);
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn dsymv_matches_nalgebra() {
    let mut r = rng(8);
    for &n in &[1, 2, 5, 30] {
        for &uplo in b"UL" {
            for &(incx, incy) in &[(1, 1), (-2, 1), (1, 3)] {
                for &(alpha, beta) in &[(1.0, 0.0), (0.3, 1.0), (-1.5, -0.5)] {
                    let s = random_sym(n, &mut r);
                    let upper = uplo == b'U';
                    let mut a = Cm::from_na(&s, n + 2);
                    for j in 0..n {
                        for i in 0..n {
                            if !in_tri(i, j, upper) {
                                a.set(i, j, f64::NAN);
                            }
                        }
                    }
                    let x = Cm::random(n, 1, n, &mut r).data;
                    let y0 = Cm::random(n, 1, n, &mut r).data;
                    let xs = strided_storage(&x, incx);
                    let mut ys = strided_storage(&y0, incy);
                    let ni = n as i32;
                    unsafe {
                        dsymv_(
                            &ch(uplo),
                            &ni,
                            &alpha,
                            a.ptr(),
                            &a.ld_i(),
                            xs.as_ptr(),
                            &incx,
                            &beta,
                            ys.as_mut_ptr(),
                            &incy,
                        );
                    }
                    let got = DMatrix::from_vec(n, 1, strided(&ys, n, incy));
                    let want = &s * DMatrix::from_vec(n, 1, x.clone()) * alpha
                        + DMatrix::from_vec(n, 1, y0.clone()) * beta;
                    assert_close(
                        &got,
                        &want,
                        1e-13,
                        &format!("dsymv n={n} {uplo} inc {incx},{incy}"),
                    );
                }
            }
        }
    }
}

#[test]
fn sgemv_and_ssymv_match_f64() {
    let mut r = rng(9);
    let n = 6;
    let s = random_sym(n, &mut r);
    let a = Cm::from_na(&s, n);
    let af = a.to_f32();
    let x: Vec<f32> = (0..n).map(|i| i as f32 - 2.0).collect();
    let xd = DMatrix::from_fn(n, 1, |i, _| x[i] as f64);
    let mut y1 = vec![0f32; n];
    let mut y2 = vec![0f32; n];
    let ni = n as i32;
    unsafe {
        sgemv_(
            &ch(b'T'),
            &ni,
            &ni,
            &1.0,
            af.as_ptr(),
            &ni,
            x.as_ptr(),
            &1,
            &0.0,
            y1.as_mut_ptr(),
            &1,
        );
        ssymv_(
            &ch(b'L'),
            &ni,
            &1.0,
            af.as_ptr(),
            &ni,
            x.as_ptr(),
            &1,
            &0.0,
            y2.as_mut_ptr(),
            &1,
        );
    }
    let want = &s * xd;
    for i in 0..n {
        assert!((y1[i] as f64 - want[i]).abs() < 1e-5);
        assert!((y2[i] as f64 - want[i]).abs() < 1e-5);
    }
}

#[test]
fn zero_dimensions_are_no_ops() {
    let a = [1.0f64; 4];
    let mut c = [5.0f64; 4];
    unsafe {
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &0,
            &2,
            &2,
            &1.0,
            a.as_ptr(),
            &1,
            a.as_ptr(),
            &2,
            &0.0,
            c.as_mut_ptr(),
            &1,
        );
        dsyrk_(
            &ch(b'U'),
            &ch(b'N'),
            &0,
            &2,
            &1.0,
            a.as_ptr(),
            &1,
            &0.0,
            c.as_mut_ptr(),
            &1,
        );
        dgemv_(
            &ch(b'N'),
            &0,
            &2,
            &1.0,
            a.as_ptr(),
            &1,
            a.as_ptr(),
            &1,
            &0.0,
            c.as_mut_ptr(),
            &1,
        );
    }
    assert_eq!(c, [5.0; 4]);
}

/// BLAS routines have no `info`: a bad argument leaves the output untouched
/// and is recorded (faer provider only).
#[cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]
#[test]
fn bad_blas_arguments_are_reported_and_output_untouched() {
    use blas_faer::{take_last_error, Error};
    let a = [1.0f64; 16];
    let mut c = [5.0f64; 16];
    let _ = take_last_error();
    unsafe {
        dgemm_(
            &ch(b'X'),
            &ch(b'N'),
            &2,
            &2,
            &2,
            &1.0,
            a.as_ptr(),
            &2,
            a.as_ptr(),
            &2,
            &0.0,
            c.as_mut_ptr(),
            &2,
        );
    }
    assert_eq!(
        take_last_error(),
        Some(Error::BadArgument {
            routine: "dgemm_",
            position: 1
        })
    );
    unsafe {
        // lda < m
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &3,
            &2,
            &2,
            &1.0,
            a.as_ptr(),
            &2,
            a.as_ptr(),
            &2,
            &0.0,
            c.as_mut_ptr(),
            &3,
        );
    }
    assert_eq!(
        take_last_error(),
        Some(Error::BadArgument {
            routine: "dgemm_",
            position: 8
        })
    );
    unsafe {
        // ldc < n for syrk
        dsyrk_(
            &ch(b'L'),
            &ch(b'T'),
            &3,
            &2,
            &1.0,
            a.as_ptr(),
            &2,
            &0.0,
            c.as_mut_ptr(),
            &2,
        );
    }
    assert_eq!(
        take_last_error(),
        Some(Error::BadArgument {
            routine: "dsyrk_",
            position: 10
        })
    );
    unsafe {
        dsyr2k_(
            &ch(b'Q'),
            &ch(b'N'),
            &2,
            &2,
            &1.0,
            a.as_ptr(),
            &2,
            a.as_ptr(),
            &2,
            &0.0,
            c.as_mut_ptr(),
            &2,
        );
    }
    assert_eq!(
        take_last_error(),
        Some(Error::BadArgument {
            routine: "dsyr2k_",
            position: 1
        })
    );
    unsafe {
        dgemv_(
            &ch(b'N'),
            &2,
            &2,
            &1.0,
            a.as_ptr(),
            &2,
            a.as_ptr(),
            &0,
            &0.0,
            c.as_mut_ptr(),
            &1,
        );
    }
    assert_eq!(
        take_last_error(),
        Some(Error::BadArgument {
            routine: "dgemv_",
            position: 8
        })
    );
    unsafe {
        dsymv_(
            &ch(b'U'),
            &-1,
            &1.0,
            a.as_ptr(),
            &2,
            a.as_ptr(),
            &1,
            &0.0,
            c.as_mut_ptr(),
            &1,
        );
    }
    assert_eq!(
        take_last_error(),
        Some(Error::BadArgument {
            routine: "dsymv_",
            position: 2
        })
    );
    assert_eq!(c, [5.0; 16]);
}
