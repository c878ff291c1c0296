//! Heap use in the steady state: with the workspace sizes their queries
//! return, the LAPACK routines do not allocate (faer's scratch lives in the
//! caller's `work`); `?potrf` (no workspace argument) and `?gemm` do not
//! allocate for n ≤ 60 (scratch on the stack). Measured with a counting
//! global allocator.

#![cfg(all(feature = "faer-provider", not(feature = "system-openblas")))]

mod common;

use common::*;
use core::ffi::c_int;

#[path = "../../bench-support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations_during as allocs_during;

#[test]
fn lapack_routines_do_not_allocate_with_queried_workspace() {
    let mut r = rng(31);
    // round 0 warms up: faer's matmul backend performs a one-time,
    // process-wide initialisation (hundreds of small allocations, seen at the
    // first product of size ≥ ~16); round 1 is the steady state
    for round in 0..2 {
        for &n in &[4usize, 10, 30, 60] {
            let ni = n as i32;
            let s = random_sym(n, &mut r);
            let spd = random_spd(n, &mut r);
            // dsyevr, jobz = V, range = A (Clarabel's call)
            let mut a = Cm::from_na(&s, n);
            let (mut w, mut z, mut isuppz) =
                (vec![0.0; n], vec![0.0; n * n], vec![0 as c_int; 2 * n]);
            let (mut work, mut iwork) = (vec![0.0; 1], vec![0 as c_int; 1]);
            let (mut m, mut info) = (0, 0);
            for pass in 0..2 {
                let (lw, liw) = if pass == 0 {
                    (-1, -1)
                } else {
                    (work.len() as i32, iwork.len() as i32)
                };
                let k = allocs_during(|| unsafe {
                    dsyevr_(
                        &ch(b'V'),
                        &ch(b'A'),
                        &ch(b'U'),
                        &ni,
                        a.mptr(),
                        &ni,
                        &0.0,
                        &0.0,
                        &0,
                        &0,
                        &-1.0,
                        &mut m,
                        w.as_mut_ptr(),
                        z.as_mut_ptr(),
                        &ni,
                        isuppz.as_mut_ptr(),
                        work.as_mut_ptr(),
                        &lw,
                        iwork.as_mut_ptr(),
                        &liw,
                        &mut info,
                    );
                });
                assert_eq!(info, 0);
                if pass == 0 {
                    work = vec![0.0; work[0] as usize];
                    iwork = vec![0; iwork[0] as usize];
                } else {
                    assert!(round == 0 || k == 0, "dsyevr n={n} allocated {k} times");
                }
            }
            // dgesdd, jobz = S (Clarabel's call)
            let a = Cm::from_na(&s, n);
            let (mut sv, mut u, mut vt) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
            let mut work = vec![0.0; 1];
            let mut iwork = vec![0 as c_int; 8 * n];
            for pass in 0..2 {
                let lw = if pass == 0 { -1 } else { work.len() as i32 };
                let mut ac = a.clone();
                let k = allocs_during(|| unsafe {
                    dgesdd_(
                        &ch(b'S'),
                        &ni,
                        &ni,
                        ac.mptr(),
                        &ni,
                        sv.as_mut_ptr(),
                        u.as_mut_ptr(),
                        &ni,
                        vt.as_mut_ptr(),
                        &ni,
                        work.as_mut_ptr(),
                        &lw,
                        iwork.as_mut_ptr(),
                        &mut info,
                    );
                });
                assert_eq!(info, 0);
                if pass == 0 {
                    work = vec![0.0; work[0] as usize];
                } else {
                    assert!(round == 0 || k == 0, "dgesdd n={n} allocated {k} times");
                }
            }
            // dpotrf, uplo = L (Clarabel's call)
            let mut a = Cm::from_na(&spd, n);
            let k = allocs_during(|| unsafe { dpotrf_(&ch(b'L'), &ni, a.mptr(), &ni, &mut info) });
            assert_eq!(info, 0);
            assert!(round == 0 || k == 0, "dpotrf n={n} allocated {k} times");
            // dgemm (faer's matmul)
            let b = Cm::from_na(&s, n);
            let mut c = Cm::filled(n, n, n, 0.0);
            let k = allocs_during(|| unsafe {
                dgemm_(
                    &ch(b'N'),
                    &ch(b'T'),
                    &ni,
                    &ni,
                    &ni,
                    &1.0,
                    b.ptr(),
                    &ni,
                    b.ptr(),
                    &ni,
                    &0.0,
                    c.mptr(),
                    &ni,
                );
            });
            assert!(round == 0 || k == 0, "dgemm n={n} allocated {k} times");
        }
    }
}

#[test]
fn smaller_lapack_workspaces_still_work() {
    // lwork at the LAPACK minimum (below what faer's scratch needs): the
    // temporaries then come from the stack or the heap
    let mut r = rng(32);
    let n = 30usize;
    let ni = n as i32;
    let s = random_sym(n, &mut r);
    let mut ev: Vec<f64> = s
        .clone()
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .collect();
    ev.sort_by(|a, b| a.partial_cmp(b).unwrap());
    for &range in b"AI" {
        let mut a = Cm::from_na(&s, n);
        let (mut w, mut z, mut isuppz) = (vec![0.0; n], vec![0.0; n * n], vec![0 as c_int; 2 * n]);
        let (mut work, mut iwork) = (vec![0.0; 26 * n], vec![0 as c_int; 10 * n]);
        let (mut m, mut info) = (0, 0);
        let (lw, liw) = (work.len() as i32, iwork.len() as i32);
        unsafe {
            dsyevr_(
                &ch(b'V'),
                &ch(range),
                &ch(b'L'),
                &ni,
                a.mptr(),
                &ni,
                &0.0,
                &0.0,
                &2,
                &29,
                &-1.0,
                &mut m,
                w.as_mut_ptr(),
                z.as_mut_ptr(),
                &ni,
                isuppz.as_mut_ptr(),
                work.as_mut_ptr(),
                &lw,
                iwork.as_mut_ptr(),
                &liw,
                &mut info,
            );
        }
        assert_eq!(info, 0);
        let first = if range == b'A' { 0 } else { 1 };
        assert_eq!(m as usize, if range == b'A' { n } else { 28 });
        for j in 0..m as usize {
            assert!((w[j] - ev[first + j]).abs() < 1e-12);
        }
    }
    let a = Cm::random(n, n, n, &mut r);
    let sv_ref = a.to_na().svd(false, false).singular_values;
    let mut sv_ref: Vec<f64> = sv_ref.iter().copied().collect();
    sv_ref.sort_by(|a, b| b.partial_cmp(a).unwrap());
    let mut ac = a.clone();
    let (mut sv, mut u, mut vt) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
    let mut work = vec![0.0; 3 * n * n + 7 * n];
    let mut iwork = vec![0 as c_int; 8 * n];
    let mut info = 0;
    unsafe {
        dgesdd_(
            &ch(b'S'),
            &ni,
            &ni,
            ac.mptr(),
            &ni,
            sv.as_mut_ptr(),
            u.as_mut_ptr(),
            &ni,
            vt.as_mut_ptr(),
            &ni,
            work.as_mut_ptr(),
            &(work.len() as i32),
            iwork.as_mut_ptr(),
            &mut info,
        );
    }
    assert_eq!(info, 0);
    for i in 0..n {
        assert!((sv[i] - sv_ref[i]).abs() < 1e-12);
    }
}
