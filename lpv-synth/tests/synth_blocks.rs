//! The block decomposition of the syntheses (`lpv_synth::blocks`)
//! on hand-built plants: what it detects (and what it must not), that the
//! decomposed and coupled solves agree on γ_o and γ_c, and that the
//! full-size verification of an assembled point is not vacuous.

use lmi_core::{SolverSettings, VerifyTolerances};
use lpv_model::design::ObserverFormulation;
use lpv_runtime::gains::Disc;
use lpv_synth::{
    blocks::{self, BlockStructure},
    controller::verify_controller,
    ruio::verify_ruio,
    synthesize_controller, synthesize_ruio, ControllerScaling, ControllerSpec, CostBound,
    Decoupling, Performance, PlantData, Relaxation, RuioScaling, RuioSpec,
};
use nalgebra::DMatrix;

const TS: f64 = 0.01;

/// `n` sampled double integrators (ZOH-exact), state `[q̇₁..q̇ₙ, q₁..qₙ]`,
/// every state measured, `q` regulated; `coupling` adds `coupling · Ts` from
/// joint 2's velocity into joint 1's acceleration (0: uncoupled).
fn integrators(n: usize, coupling: f64) -> PlantData {
    let nx = 2 * n;
    let mut a = DMatrix::identity(nx, nx);
    let mut b = DMatrix::zeros(nx, n);
    for i in 0..n {
        a[(n + i, i)] = TS;
        b[(i, i)] = TS;
        b[(n + i, i)] = TS * TS / 2.0;
    }
    if n > 1 {
        a[(0, 1)] = coupling * TS;
    }
    PlantData {
        a: vec![a],
        b: vec![b],
        c: DMatrix::identity(nx, nx),
        c_r: DMatrix::from_fn(n, nx, |i, j| if j == n + i { 1.0 } else { 0.0 }),
    }
}

/// Per-joint weights that differ between joints (so the blocks' γ differ
/// and γ = max over blocks is tested, not a tie).
fn controller(n: usize) -> ControllerSpec {
    let q: Vec<f64> = (0..n)
        .map(|i| 1.0 / (1.0 + i as f64))
        .chain((0..n).map(|i| 10.0 * (1.0 + 0.5 * i as f64)))
        .collect();
    let r: Vec<f64> = (0..n).map(|i| 0.01 * (1.0 + i as f64)).collect();
    ControllerSpec {
        name: "shifting".into(),
        q_c: DMatrix::from_diagonal(&q.into()),
        r_c: DMatrix::from_diagonal(&r.into()),
        regions: vec![Some(Disc {
            sigma: 0.5,
            rho: 0.499,
        })],
        relaxation: Relaxation::Polya(2),
        performance: Performance::Optimal,
        bound: CostBound::LambdaMax,
        margin: 1e-6,
        scaling: ControllerScaling::Balanced,
    }
}

fn observer(n: usize) -> RuioSpec {
    let nx = 2 * n;
    let q: Vec<f64> = (0..nx).map(|i| 1e-6 * (1.0 + i as f64)).collect();
    let r: Vec<f64> = (0..nx).map(|i| 1e-7 * (1.0 + 0.3 * i as f64)).collect();
    RuioSpec {
        q_o: DMatrix::from_diagonal(&q.into()),
        r_o: DMatrix::from_diagonal(&r.into()),
        region: Some(Disc {
            sigma: 0.45,
            rho: 0.44,
        }),
        relaxation: Relaxation::Polya(2),
        performance: Performance::Optimal,
        formulation: ObserverFormulation::PerVertex,
        scaling: RuioScaling::Auto {
            state_range: vec![3.0; nx],
        },
        decoupling: Decoupling::Eliminated,
        unknown_input: (0..n).collect(),
        margin: 1e-6,
    }
}

fn detect(plant: &PlantData, n: usize, tol: f64) -> Option<BlockStructure> {
    let c = controller(n);
    let o = observer(n);
    blocks::detect_blocks(plant, &[&c.q_c, &o.q_o], &[&c.r_c], &[&o.r_o], tol).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs())
}

#[test]
fn detection_finds_the_joints_and_only_them() {
    let n = 3;
    let st = detect(&integrators(n, 0.0), n, blocks::DEFAULT_BLOCK_TOL).expect("3 blocks");
    assert_eq!(st.blocks.len(), 3);
    for (i, b) in st.blocks.iter().enumerate() {
        assert_eq!(b.states, vec![i, n + i]);
        assert_eq!(b.inputs, vec![i]);
        assert_eq!(b.outputs, vec![i, n + i]);
        assert_eq!(b.refs, vec![i]);
    }
    // A coupling above the tolerance merges joints 1 and 2.
    let st = detect(&integrators(n, 1e-3), n, blocks::DEFAULT_BLOCK_TOL).expect("2 blocks");
    assert_eq!(st.blocks.len(), 2);
    assert_eq!(st.blocks[0].states, vec![0, 1, n, n + 1]);
    // Couplings through a weight or a sensor count too.
    let plant = integrators(n, 0.0);
    let mut c = controller(n);
    c.r_c[(0, 2)] = 1e-4;
    c.r_c[(2, 0)] = 1e-4;
    let o = observer(n);
    let st = blocks::detect_blocks(&plant, &[&c.q_c, &o.q_o], &[&c.r_c], &[&o.r_o], 1e-12)
        .unwrap()
        .expect("2 blocks");
    assert_eq!(st.blocks[0].inputs, vec![0, 2]);
    let mut p2 = integrators(n, 0.0);
    p2.c[(0, 2)] = 0.5; // output 1 sees q̇₁ and q̇₃
    let st = detect(&p2, n, 1e-12).expect("2 blocks");
    assert_eq!(st.blocks[0].states, vec![0, 2, n, n + 2]);
    // Fully coupled (all joints linked): no decomposition.
    let mut p3 = integrators(n, 0.0);
    p3.a[0][(0, 1)] = 0.1;
    p3.a[0][(1, 2)] = 0.1;
    assert!(detect(&p3, n, 1e-12).is_none());
    // A block the syntheses cannot pose alone (joint 3 unmeasured): none.
    let mut p4 = integrators(n, 0.0);
    p4.c = p4.c.remove_rows_at(&[2, n + 2]);
    let o4 = RuioSpec {
        r_o: DMatrix::identity(2 * n - 2, 2 * n - 2) * 1e-7,
        ..observer(n)
    };
    let c4 = controller(n);
    assert!(
        blocks::detect_blocks(&p4, &[&c4.q_c], &[&c4.r_c], &[&o4.r_o], 1e-12)
            .unwrap()
            .is_none()
    );
    // Bad input is a typed error, not a panic.
    let bad = DMatrix::<f64>::identity(2, 2);
    assert!(blocks::detect_blocks(&plant, &[&bad], &[], &[], 1e-12).is_err());
    assert!(blocks::detect_blocks(&plant, &[], &[], &[], f64::NAN).is_err());
}

/// The oracle: the coupled solve (one SDP at full size) and the decomposed
/// one (one per joint, assembled) reach the same optimum, and both certify.
#[test]
fn decomposed_and_coupled_solves_agree() {
    let n = 3;
    let plant = integrators(n, 0.0);
    let st = detect(&plant, n, blocks::DEFAULT_BLOCK_TOL).unwrap();
    let (settings, tol) = (SolverSettings::default(), VerifyTolerances::default());

    let spec = controller(n);
    let coupled = synthesize_controller(&plant, &spec, TS, &settings, &tol).unwrap();
    let split =
        blocks::synthesize_controller_blocks(&plant, &spec, &st, TS, &settings, &tol).unwrap();
    coupled.require_certified().unwrap();
    split.require_certified().unwrap();
    assert!(
        rel(coupled.gamma, split.gamma) < 1e-4,
        "γ_c coupled {:.8e}, decomposed {:.8e}",
        coupled.gamma,
        split.gamma
    );
    // the assembled gains are block diagonal
    let k = &split.k[0][0];
    for i in 0..n {
        for j in 0..2 * n {
            if j != i && j != n + i {
                assert_eq!(k[(i, j)], 0.0);
            }
        }
    }

    let spec = observer(n);
    let coupled = synthesize_ruio(&plant, &spec, &settings, &tol).unwrap();
    let split = blocks::synthesize_ruio_blocks(&plant, &spec, &st, &settings, &tol).unwrap();
    coupled.require_certified().unwrap();
    split.require_certified().unwrap();
    assert!(
        rel(coupled.gamma, split.gamma) < 1e-4,
        "γ_o coupled {:.8e}, decomposed {:.8e}",
        coupled.gamma,
        split.gamma
    );
}

/// The full-size verification evaluates the unmodified LMIs: a coupling
/// dropped by a loose tolerance is still in them, and a wrong gain fails.
#[test]
fn full_size_verification_is_not_vacuous() {
    let n = 2;
    let (settings, tol) = (SolverSettings::default(), VerifyTolerances::default());
    let spec = controller(n);
    // Decompose a plant whose coupling (1e-6 relative) is below a loose
    // tolerance: the assembled point certifies on the coupled LMIs, which
    // tolerate so small a coupling.
    let small = integrators(n, 1e-4);
    let st = detect(&small, n, 1e-5).expect("the coupling is below 1e-5");
    let d = blocks::synthesize_controller_blocks(&small, &spec, &st, TS, &settings, &tol).unwrap();
    d.require_certified().unwrap();
    // The same gains on a strongly coupled plant: its LMIs fail.
    let strong = integrators(n, 50.0);
    let rep = verify_controller(&strong, &spec, &d.y, &d.k, d.gamma, &tol).unwrap();
    assert!(!rep.passed(), "{rep}");
    // A sign-flipped gain fails on the plant it was made for.
    let mut k = d.k.clone();
    k[0][0] = -&k[0][0];
    assert!(!verify_controller(&small, &spec, &d.y, &k, d.gamma, &tol)
        .unwrap()
        .passed());
    // γ below the optimum fails the bound (32b).
    assert!(
        !verify_controller(&small, &spec, &d.y, &d.k, 0.5 * d.gamma, &tol)
            .unwrap()
            .passed()
    );
    // The RUIO: the assembled design passes, a halved γ_o does not.
    let o = observer(n);
    let plant = integrators(n, 0.0);
    let st = detect(&plant, n, 1e-12).unwrap();
    let r = blocks::synthesize_ruio_blocks(&plant, &o, &st, &settings, &tol).unwrap();
    r.require_certified().unwrap();
    assert!(verify_ruio(&plant, &o, &r, &tol).unwrap().passed());
    let mut low = r.clone();
    low.gamma *= 0.5;
    assert!(!verify_ruio(&plant, &o, &low, &tol).unwrap().passed());
}

/// Why each joint's 2-region shifting problem is (nearly) infeasible at the
/// paper's overlap on the arms (docs/arms.md, "Shifting on the arms"): with
/// one common `Y` for both regions, the disc LMI of region k bounds the
/// `Y`-weighted norm of `M_k = A − B K_k − σ_k I` by `ρ_k`. One input per
/// joint block (B of rank 1, 2 states) leaves `v ≠ 0` with
/// `(K_fast − K_slow) v = 0`, so `(M_slow − M_fast) v = (σ_fast − σ_slow) v`
/// and the triangle inequality gives `|σ_fast − σ_slow| < ρ_slow + ρ_fast`
/// whatever the gains: the two discs must intersect. Checked on one
/// normalised joint (a sampled double integrator, this file's weights)
/// with the regions of Eq. (31) for `init`'s arm settling range (0.1–2 s,
/// κ = 2 %): disjoint discs are not certified although each alone is; at
/// p = −10 (what the arms certify with) the pair is certified; at the
/// paper's p = −1.3 the discs overlap by a sliver, 0.021 of the real axis
/// against widths of 0.149 and 0.177 (on this joint the pair then
/// certifies too: printed, not asserted).
#[test]
#[allow(clippy::print_stderr)] // prints what it measured (--nocapture)
fn two_regions_with_one_input_need_intersecting_discs() {
    use lpv_synth::regions::{disc_from_span, shifting_region};
    let plant = integrators(1, 0.0);
    let spec_for = |regions: Vec<Disc>| ControllerSpec {
        regions: regions.into_iter().map(Some).collect(),
        relaxation: Relaxation::Pairwise,
        ..controller(1)
    };
    let settings = SolverSettings::tight();
    let tol = VerifyTolerances::default();
    let solve = |regions: Vec<Disc>| {
        synthesize_controller(&plant, &spec_for(regions), TS, &settings, &tol)
            .map(|c| c.certificate.certified)
    };
    let arm = |p: f64| {
        let s = arm_spec(p, 1);
        // fast (s = 0) and slow (s = 1)
        [0.0, 1.0].map(|lvl| shifting_region(&s, lvl).unwrap().disc)
    };
    let [fast, slow] = arm(-1.3);
    let gap = (fast.sigma - slow.sigma).abs() - (fast.rho + slow.rho);
    assert!(
        gap < 0.0 && gap > -0.03,
        "p = −1.3: the discs overlap by {}",
        -gap
    );
    // Disjoint discs (the arm's fast disc, the slow one with the overlap
    // cut out): infeasible, whatever the gains; each alone is certified (the
    // obstruction is the pair).
    let s_hi = slow.sigma + slow.rho;
    let cut = [fast, disc_from_span(0.83, s_hi)];
    let pair = solve(cut.to_vec());
    let alone = cut.map(|c| solve(vec![c]));
    let wide = solve(arm(-10.0).to_vec());
    let paper = solve(vec![fast, slow]);
    eprintln!("disjoint pair {pair:?}\nalone {alone:?}\np = −10 {wide:?}\np = −1.3 {paper:?}");
    assert!(!matches!(pair, Ok(true)), "disjoint discs certified");
    for (c, r) in cut.iter().zip(&alone) {
        assert!(matches!(r, Ok(true)), "{c:?} alone: {r:?}");
    }
    assert!(matches!(wide, Ok(true)), "p = −10: {wide:?}");
}

/// `λmax` of a symmetric 2×2 or larger matrix (symmetrised), and the
/// eigenvalue moduli of a 2×2 real matrix as complex numbers: the test's
/// own eigenvalues, independent of lpv-synth's.
fn lam_max(m: &DMatrix<f64>) -> f64 {
    ((m + m.transpose()) * 0.5).symmetric_eigenvalues().max()
}

fn eig2(m: &DMatrix<f64>) -> [nalgebra::Complex<f64>; 2] {
    let (tr, det) = (m[(0, 0)] + m[(1, 1)], m.determinant());
    let d = nalgebra::Complex::new(tr * tr / 4.0 - det, 0.0).sqrt();
    let c = nalgebra::Complex::new(tr / 2.0, 0.0);
    [c + d, c - d]
}

/// The shifting regions of Eq. (31) for `init`'s arm settling range
/// (0.1–2 s, κ = 2 %) with overlap `p` and `n_psi` shifting parameters.
fn arm_spec(p: f64, n_psi: usize) -> lpv_synth::regions::ShiftingRegionSpec {
    lpv_synth::regions::ShiftingRegionSpec {
        settling: lpv_synth::regions::SettlingRange {
            t_min: 0.1,
            t_max: 2.0,
        },
        kappa: 0.02,
        p,
        ts: TS,
        n_psi,
    }
}

/// The discs of [`arm_spec`]`(p, n_psi)` in shifting-vertex order (one
/// parameter: `[slow (ψ = 0), fast (ψ = 1)]`).
fn arm_regions(p: f64, n_psi: usize) -> Vec<Disc> {
    let r = lpv_synth::regions::shifting_regions_by_vertex(&arm_spec(p, n_psi)).unwrap();
    r.iter().map(|r| r.disc).collect()
}

/// The vertex-Lyapunov form (`lpv_synth::vertex`, docs/arms.md "Vertex
/// Lyapunov matrices") on one normalised joint. The common slack `G`
/// (`K_k = W_k G⁻¹`) keeps the previous test's obstruction: the disc LMI
/// of vertex k implies `(I ∓ M_k/ρ_k) G + (·)ᵀ ≻ 0`, and for `v` in the
/// null space of `K_slow − K_fast`, `z = G⁻¹v`: `|zᵀM_k v| < ρ_k zᵀv` with
/// `zᵀ(M_slow − M_fast)v = (σ_fast − σ_slow) zᵀv`, `zᵀv > 0`; so disjoint
/// discs are not certified by this form either. At the paper's p = −1.3
/// it certifies with a slow gain below half the fast one. What it
/// certifies is recomputed here with this test's own eigenvalues: the
/// decrease `A_iᵀ S_j⁻¹ A_i − S_i⁻¹ + Q + K_iᵀ R K_i ≺ 0` at all four
/// pairs (i, j), `S_i⁻¹ ⪯ γ_c I`, and each vertex loop's poles in its disc;
/// and lpv-synth's own check (`vertex_checks`) rejects a halved γ_c and
/// the two gains swapped.
#[test]
#[allow(clippy::print_stderr)] // -- --nocapture prints the measured gains
fn vertex_lyapunov_certifies_the_papers_overlap_not_disjoint_discs() {
    use lpv_synth::vertex::{synthesize_vertex_block, vertex_checks};
    let plant = integrators(1, 0.0);
    let settings = SolverSettings::tight();
    let tol = VerifyTolerances::default();
    let (a, b) = (&plant.a[0], &plant.b[0]);
    let check = |regions: &[Disc]| {
        let spec = ControllerSpec {
            regions: regions.iter().copied().map(Some).collect(),
            relaxation: Relaxation::Pairwise,
            ..controller(1)
        };
        let v = synthesize_vertex_block(&plant, &spec, TS, &settings, &tol).unwrap();
        assert!(
            v.design.certificate.certified,
            "{:#?}",
            v.design.certificate
        );
        let k = &v.design.k[0];
        for i in 0..2 {
            let acl = a - b * &k[i];
            let pi = v.s[i].clone().try_inverse().unwrap();
            assert!(lam_max(&pi) <= v.design.gamma, "bound at vertex {i}");
            for j in 0..2 {
                let pj = v.s[j].clone().try_inverse().unwrap();
                let m = acl.transpose() * pj * &acl - &pi
                    + &spec.q_c
                    + k[i].transpose() * &spec.r_c * &k[i];
                assert!(lam_max(&m) < 0.0, "decrease {i} → {j}: {}", lam_max(&m));
            }
            let d = regions[i];
            for z in eig2(&acl) {
                assert!(
                    (z - d.sigma).norm() < d.rho,
                    "vertex {i}: pole {z} outside {d:?}"
                );
            }
        }
        let ok = |k: &[DMatrix<f64>], g: f64| {
            vertex_checks(&plant, &spec, k, &v.s, g)
                .iter()
                .all(|m| m.ok)
        };
        assert!(ok(k, v.design.gamma));
        assert!(!ok(k, 0.5 * v.design.gamma));
        assert!(!ok(&[k[1].clone(), k[0].clone()], v.design.gamma));
        // K = [K_q̇, K_q]: the position gain of each vertex
        (k[0][(0, 1)], k[1][(0, 1)])
    };
    let paper = arm_regions(-1.3, 1);
    let (slow, fast) = (paper[0], paper[1]);
    assert!(slow.sigma > fast.sigma, "{paper:?}");
    // disjoint: the slow disc cut to start right of the fast one
    let cut = [
        lpv_synth::regions::disc_from_span(0.83, slow.sigma + slow.rho),
        fast,
    ];
    assert!((cut[0].sigma - cut[1].sigma).abs() > cut[0].rho + cut[1].rho);
    let spec = ControllerSpec {
        regions: cut.iter().copied().map(Some).collect(),
        relaxation: Relaxation::Pairwise,
        ..controller(1)
    };
    let disjoint = synthesize_vertex_block(&plant, &spec, TS, &settings, &tol);
    eprintln!(
        "disjoint discs, vertex form: {:?}",
        disjoint.as_ref().map(|v| v.design.certificate.certified)
    );
    assert!(
        !matches!(&disjoint, Ok(v) if v.design.certificate.certified),
        "disjoint discs certified"
    );
    let (ks, kf) = check(&paper);
    eprintln!("p = −1.3: K_q slow {ks:.3}, fast {kf:.3}");
    assert!(ks < 0.5 * kf, "p = −1.3: slow {ks}, fast {kf}");
}

/// The per-joint shifting law with vertex Lyapunov matrices at full size
/// (3 joints, 8 vertex gains, the paper's p = −1.3): certified, with the
/// full-size own check of the assembled law (64 vertex pairs) in the
/// certificate, and each gain row from its own joint's slow or fast gain.
#[test]
fn vertex_shifting_blocks_are_certified_at_full_size() {
    use lpv_synth::vertex::ShiftingLyapunov;
    let n = 3;
    let plant = integrators(n, 0.0);
    let st = detect(&plant, n, blocks::DEFAULT_BLOCK_TOL).unwrap();
    let rs = arm_spec(-1.3, n);
    let spec = ControllerSpec {
        regions: arm_regions(-1.3, n).into_iter().map(Some).collect(),
        ..controller(n)
    };
    let (settings, tol) = (SolverSettings::default(), VerifyTolerances::default());
    let d = blocks::synthesize_shifting_blocks(
        &plant,
        &spec,
        &rs,
        &st,
        TS,
        &settings,
        &tol,
        ShiftingLyapunov::Vertex,
    )
    .unwrap();
    d.require_certified().unwrap();
    let full: Vec<_> = d
        .certificate
        .pole_checks
        .iter()
        .filter(|m| m.label.starts_with("full size, assembled"))
        .collect();
    assert_eq!(full.len(), 3, "{:#?}", d.certificate.pole_checks);
    assert!(
        full[0].label.contains("64 vertex pairs"),
        "{}",
        full[0].label
    );
    assert!(full.iter().all(|m| m.ok && m.value < 0.0), "{full:#?}");
    let k = &d.k[0];
    assert_eq!(k.len(), 1 << n);
    for (m, km) in k.iter().enumerate() {
        for i in 0..n {
            let own = &k[m & (1 << i)];
            for j in 0..2 * n {
                assert_eq!(km[(i, j)], own[(i, j)], "vertex {m}, joint {}", i + 1);
            }
        }
    }
}

/// `[controller] lyapunov`: `"vertex"` on a torque-input design (the head)
/// is a loader error naming the key and the input it needs; `"common"` is
/// the default and loads.
#[test]
fn vertex_lyapunov_needs_the_inertia_normalised_input() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../designs/tiago_head.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let with = |v: &str| {
        text.replacen(
            "\n[controller]\n",
            &format!("\n[controller]\nlyapunov = {v}\n"),
            1,
        )
    };
    let d = lpv_model::Design::from_toml_str(&with("\"common\""), &path).unwrap();
    assert_eq!(
        d.controller.lyapunov,
        lpv_model::design::ControllerLyapunov::Common
    );
    let e = match lpv_model::Design::from_toml_str(&with("\"vertex\""), &path) {
        Ok(_) => panic!("vertex on a torque-input design loads"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("controller.lyapunov") && e.contains("inertia_normalised"),
        "{e}"
    );
    assert!(lpv_model::Design::from_toml_str(&with("\"ragged\""), &path).is_err());
}
