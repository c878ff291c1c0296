//! The paper's case study: the TIAGo head's RUIO (Polya r = 5) and shifting
//! controller (Polya r = 3, four regions) are feasible and certified; the
//! certificates are checked again here with independent eigen-decompositions
//! (nalgebra, not lmi-core's faer); Table 3; the region of each shifting
//! vertex; scaling invariance of γ_o; typed errors for infeasible designs.

use lpv_model::design::ObserverFormulation;
use lpv_model::{Design, LpvModel};
use lpv_runtime::gains::{to_dmatrix, Disc, Provenance};
use lpv_synth::{
    self as synth, regions, ruio, synthesize_controller, synthesize_ruio, Relaxation, RuioScaling,
    SynthError, SynthOptions, SynthOutput,
};
use nalgebra::{Complex, DMatrix};
use std::sync::OnceLock;

fn design_path() -> String {
    format!("{}/../designs/tiago_head.toml", env!("CARGO_MANIFEST_DIR"))
}

fn load() -> &'static (Design, LpvModel) {
    static CELL: OnceLock<(Design, LpvModel)> = OnceLock::new();
    CELL.get_or_init(|| {
        let d = Design::from_file(design_path()).expect("design loads");
        let m = LpvModel::from_design(&d).expect("model builds");
        (d, m)
    })
}

fn provenance() -> Provenance {
    Provenance {
        lpvkit_version: "test".into(),
        design_hash: "0".repeat(64),
        design_file: design_path(),
        seed: None,
    }
}

fn output() -> &'static SynthOutput {
    static CELL: OnceLock<SynthOutput> = OnceLock::new();
    CELL.get_or_init(|| {
        let (d, m) = load();
        synth::synthesize(d, m, provenance(), &SynthOptions::default())
            .expect("TIAGo synthesis is feasible")
    })
}

fn eig(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    m.clone().complex_eigenvalues().iter().copied().collect()
}

fn in_disc(m: &DMatrix<f64>, d: Disc) -> f64 {
    eig(m)
        .iter()
        .map(|z| (z - Complex::new(d.sigma, 0.0)).norm() - d.rho)
        .fold(f64::NEG_INFINITY, f64::max)
}

#[test]
fn table3_to_the_printed_digits() {
    let spec = regions::ShiftingRegionSpec {
        settling: regions::SettlingRange {
            t_min: 0.5,
            t_max: 20.0,
        },
        kappa: 0.02,
        p: -1.3,
        ts: 0.01,
        n_psi: 2,
    };
    let t3 = regions::shifting_regions_table3(&spec).unwrap();
    let rho = [0.0243, 0.0246, 0.0246, 0.0249];
    let sigma = [0.9490, 0.9610, 0.9610, 0.9732];
    for k in 0..4 {
        // printed to 4 decimals: |ours − printed| ≤ half a unit of the last digit
        assert!(
            (t3[k].disc.rho - rho[k]).abs() <= 0.5e-4,
            "rho[{k}] = {}",
            t3[k].disc.rho
        );
        assert!(
            (t3[k].disc.sigma - sigma[k]).abs() <= 0.5e-4,
            "sigma[{k}] = {}",
            t3[k].disc.sigma
        );
    }
    // k = 1 fast (decay 2.71 … 7.82 1/s), k = 4 slow (0.196 … 5.31 1/s)
    assert!((t3[0].alpha - 2.7098).abs() < 1e-3 && (t3[0].beta - 7.824).abs() < 1e-3);
    assert!((t3[3].alpha - 0.1956).abs() < 1e-3 && (t3[3].beta - 5.3098).abs() < 1e-3);
    let obs = regions::observer_disc(&spec, 10.0, 0.01).unwrap();
    assert!(
        (obs.sigma - 0.2990).abs() <= 0.5e-4,
        "sigma_o = {}",
        obs.sigma
    );
    assert!((obs.rho - 0.2890).abs() <= 0.5e-4, "rho_o = {}", obs.rho);
    // shifting-vertex order is Table 3 reversed: vertex 0 (all ψ = 0, loaded) is the slow region
    let by_vertex = regions::shifting_regions_by_vertex(&spec).unwrap();
    for m in 0..4 {
        assert_eq!(by_vertex[m].disc, t3[3 - m].disc);
    }
}

#[test]
fn tiago_design_is_feasible_and_certified() {
    let out = output();
    out.require_certified().expect("every problem certified");
    let g = &out.gains;
    assert_eq!(g.certificates.len(), 2 + g.static_controllers.len());
    for c in &g.certificates {
        assert!(c.certified, "{} not certified", c.problem);
        assert!(
            c.worst_lmi < 0.0,
            "{}: worst LMI {}",
            c.problem,
            c.worst_lmi
        );
    }
    assert!(
        out.ruio.formulation.contains("Polya r = 5"),
        "{}",
        out.ruio.formulation
    );
    assert!(
        out.controller.formulation.contains("Polya r = 3"),
        "{}",
        out.controller.formulation
    );
    assert_eq!(g.controller.regions.len(), 4);
    assert_eq!(g.controller.k.len(), 4);
    assert!(g.controller.k.iter().all(|r| r.len() == 4));
    assert!(g.observer.gamma > 0.0 && g.controller.gamma > 0.0);
    // Names of the static controllers of the design.
    let names: Vec<&str> = g
        .static_controllers
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    assert_eq!(names, ["fast", "slow"]);
}

/// Independent re-check of the controller: closed loops at the vertices in
/// their region, and the LQR inequality (32a) after the Schur complement,
/// `A_clᵀ P A_cl − P + Q_c + Kᵀ R_c K ≺ 0` with `P = Y⁻¹` and `P ≺ γ_c I`.
#[test]
fn controller_poles_and_riccati_inequality_hold_independently() {
    let out = output();
    let g = &out.gains;
    let (d, m) = load();
    let p = out.controller.y.clone().try_inverse().unwrap();
    let q_c = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d.controller.q_c()));
    let r_c = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d.controller.r_c()));
    assert!(p.symmetric_eigenvalues().max() < g.controller.gamma);
    for n in 0..4 {
        for k in 0..4 {
            let kk = to_dmatrix(&g.controller.k[n][k]).unwrap();
            let acl = &m.a[n] - &m.b[n] * &kk;
            let exc = in_disc(&acl, g.controller.regions[k]);
            assert!(
                exc < 0.0,
                "vertex {n}, shifting vertex {k}: pole outside its disc by {exc}"
            );
            let ric = acl.transpose() * &p * &acl - &p + &q_c + kk.transpose() * &r_c * &kk;
            let lmax = ric.symmetric_eigenvalues().max();
            assert!(
                lmax < 0.0,
                "LQR inequality fails at ({n},{k}): λmax = {lmax}"
            );
        }
    }
}

#[test]
fn loaded_vertex_is_slow_and_unloaded_is_fast() {
    let out = output();
    let g = &out.gains;
    let (d, m) = load();
    let spec = regions::ShiftingRegionSpec {
        settling: regions::SettlingRange {
            t_min: d.controller.settling_time[0],
            t_max: d.controller.settling_time[1],
        },
        kappa: d.controller.kappa,
        p: d.controller.overlap_p,
        ts: m.ts,
        n_psi: 2,
    };
    let t3 = regions::shifting_regions_table3(&spec).unwrap();
    let (slow, fast) = (t3[3].disc, t3[0].disc);
    assert_eq!(
        g.controller.regions[0], slow,
        "ψ = (0,0) must get Table 3's slow region"
    );
    assert_eq!(
        g.controller.regions[3], fast,
        "ψ = (1,1) must get Table 3's fast region"
    );
    for n in 0..4 {
        let k_loaded = to_dmatrix(&g.controller.k[n][0]).unwrap();
        let k_free = to_dmatrix(&g.controller.k[n][3]).unwrap();
        let a_l = &m.a[n] - &m.b[n] * &k_loaded;
        let a_f = &m.a[n] - &m.b[n] * &k_free;
        assert!(
            in_disc(&a_l, slow) < 0.0,
            "vertex {n}: ψ = (0,0) poles not in the slow region"
        );
        assert!(
            in_disc(&a_f, fast) < 0.0,
            "vertex {n}: ψ = (1,1) poles not in the fast region"
        );
        // more compliance when loaded: the slow gains are smaller
        assert!(
            k_loaded.norm() < k_free.norm(),
            "vertex {n}: ‖K_loaded‖ = {} ≥ ‖K_free‖ = {}",
            k_loaded.norm(),
            k_free.norm()
        );
    }
}

#[test]
fn observer_checks_hold_independently() {
    let out = output();
    let g = &out.gains;
    let (_, m) = load();
    let c = &m.c;
    let nx = 4;
    // The shipped design decouples the tilt torque only (observer.unknown_input =
    // "measured_velocity": q̇₂ is measured, q̇₁ is not): R_n is column 2 of B_n.
    assert!(
        out.ruio.formulation.contains("R_n = columns [2] of B_n"),
        "{}",
        out.ruio.formulation
    );
    for n in 0..4 {
        let e = to_dmatrix(&g.observer.e[n]).unwrap();
        let nn = to_dmatrix(&g.observer.n[n]).unwrap();
        let l = to_dmatrix(&g.observer.l[n]).unwrap();
        let gg = to_dmatrix(&g.observer.g[n]).unwrap();
        let p = DMatrix::<f64>::identity(nx, nx) + &e * c;
        // decoupling (19b) at the vertex, relative to ‖R_n‖
        let r = m.b[n].column(1).clone_owned();
        let res = (&p * &r).norm() / r.norm();
        assert!(res < 1e-6, "vertex {n}: decoupling residual {res}");
        // G_n = P_n B_n (Eq. 20): zero on the decoupled column, the known pan torque enters.
        assert!((&gg - &p * &m.b[n]).norm() <= 1e-9 * m.b[n].norm());
        assert!(gg.column(1).norm() / r.norm() < 1e-6);
        assert!(gg.column(0).norm() / m.b[n].column(0).norm() > 0.1);
        // N_n in the observer disc, and the structure of Eq. (20)
        assert!(
            in_disc(&nn, g.observer.region) < 0.0,
            "vertex {n}: eig(N) outside the observer disc"
        );
        let k = &l + &nn * &e;
        let n_again = &p * &m.a[n] - &k * c;
        assert!((&n_again - &nn).norm() <= 1e-9 * nn.norm().max(1.0));
    }
    // observer disc as Table 3 (derived from the controller regions)
    assert!((g.observer.region.sigma - 0.2990).abs() <= 0.5e-4);
    assert!((g.observer.region.rho - 0.2890).abs() <= 0.5e-4);
}

/// `(I + E(μ) C) R(μ)` relative to `‖R(μ)‖` at the polytope centre (μ_n = 1/h), with
/// R the columns `cols` of B: computed here from the gains, not by the synthesis.
fn centre_residual(
    e: &[DMatrix<f64>],
    b: &[DMatrix<f64>],
    c: &DMatrix<f64>,
    cols: &[usize],
) -> f64 {
    let h = e.len() as f64;
    let e_mu = e
        .iter()
        .fold(DMatrix::zeros(e[0].nrows(), e[0].ncols()), |a, m| a + m / h);
    let b_mu = b
        .iter()
        .fold(DMatrix::zeros(b[0].nrows(), b[0].ncols()), |a, m| a + m / h);
    let r = b_mu.select_columns(cols);
    let p = DMatrix::<f64>::identity(e_mu.nrows(), e_mu.nrows()) + e_mu * c;
    (p * &r).norm() / r.norm()
}

/// The finding behind `observer.unknown_input` (docs/paper-readings.md, "The RUIO's unknown input"):
/// decoupling both torques, as the paper does (R_n = B_n), is certified at the vertices
/// but decouples nothing inside the polytope (the E_n rely on the sign of φ₂), with
/// gains ~1e4 and more; decoupling only the tilt torque holds inside to ~1e-6 with
/// modest gains.
#[test]
fn paper_unknown_input_decouples_only_at_the_vertices() {
    let (d, m) = load();
    let opts = SynthOptions::default();
    let mut dp = synth::design_problems(d, m, &opts).unwrap();
    let ours = output();
    let e_ours: Vec<DMatrix<f64>> = ours
        .gains
        .observer
        .e
        .iter()
        .map(|r| to_dmatrix(r).unwrap())
        .collect();
    let res_ours = centre_residual(&e_ours, &m.b, &m.c, &[1]);
    assert!(
        res_ours < 1e-5,
        "tilt-only decoupling residual at the centre {res_ours}"
    );
    let big = |e: &[DMatrix<f64>]| e.iter().map(|m| m.amax()).fold(0.0, f64::max);
    assert!(big(&e_ours) < 1e3, "largest |E_n| entry {}", big(&e_ours));

    dp.ruio.unknown_input = vec![0, 1];
    let all = synthesize_ruio(&dp.plant, &dp.ruio, &opts.settings, &opts.tol).unwrap();
    all.require_certified().unwrap();
    for n in 0..4 {
        let p = DMatrix::<f64>::identity(4, 4) + &all.e[n] * &m.c;
        let res = (&p * &m.b[n]).norm() / m.b[n].norm();
        assert!(res < 1e-6, "vertex {n}: residual {res}");
    }
    let res_all = centre_residual(&all.e, &m.b, &m.c, &[0, 1]);
    assert!(
        res_all > 0.1,
        "R_n = B_n decouples at the centre too ({res_all}): the finding changed"
    );
    assert!(big(&all.e) > 1e4, "largest |E_n| entry {}", big(&all.e));
}

/// The optimum does not depend on the first guess of the scaling (docs/paper-readings.md,
/// "Numerics"): two first guesses 300× apart for the unmeasured q̇₁ agree after
/// self-scaling, and a fixed (manual) scaling never beats them.
#[test]
fn ruio_gamma_is_invariant_under_scaling() {
    let (d, m) = load();
    let dp = synth::design_problems(d, m, &SynthOptions::default()).unwrap();
    let opts = SynthOptions::default();
    let auto = synthesize_ruio(&dp.plant, &dp.ruio, &opts.settings, &opts.tol).unwrap();
    auto.require_certified().unwrap();
    let mut spec = dp.ruio.clone();
    spec.scaling = RuioScaling::Auto {
        state_range: vec![0.01, 3.0, 1.31, 1.05],
    };
    let other = synthesize_ruio(&dp.plant, &spec, &opts.settings, &opts.tol).unwrap();
    other.require_certified().unwrap();
    let rel = (auto.gamma - other.gamma).abs() / auto.gamma;
    assert!(
        rel < 1e-3,
        "γ_o = {} vs {} from another first guess: relative difference {rel}",
        auto.gamma,
        other.gamma
    );
    spec.scaling = RuioScaling::Manual {
        cost: 0.5,
        state: vec![30.0, 6.0e-4, 2.5e-4, 1.5e-4],
        output: vec![6.0e-4, 2.0e-4, 1.7e-4],
    };
    let fixed = synthesize_ruio(&dp.plant, &spec, &opts.settings, &opts.tol).unwrap();
    fixed.require_certified().unwrap();
    assert!(
        fixed.gamma >= auto.gamma * (1.0 - 1e-3),
        "a fixed scaling reached γ_o = {} below the self-scaled {}",
        fixed.gamma,
        auto.gamma
    );
}

#[test]
fn single_e_is_reported_infeasible_with_the_rank_condition() {
    let (d, m) = load();
    let dp = synth::design_problems(d, m, &SynthOptions::default()).unwrap();
    // The paper's R_n = B_n (both torques).
    let (rcr, rr) = ruio::single_e_ranks(&dp.plant, &[0, 1]);
    assert_eq!(
        (rcr, rr),
        (3, 4),
        "docs/paper-readings.md: rank(C R) = 3 < rank(R) = 4"
    );
    let mut spec = dp.ruio.clone();
    spec.formulation = ObserverFormulation::SingleE;
    spec.unknown_input = vec![0, 1];
    let opts = SynthOptions::default();
    match synthesize_ruio(&dp.plant, &spec, &opts.settings, &opts.tol) {
        Err(SynthError::Infeasible {
            problem,
            formulation,
            status,
            relax,
        }) => {
            assert_eq!(problem, "ruio");
            assert!(formulation.contains("single_e"));
            assert!(status.contains("3 < 4"), "{status}");
            assert!(relax.contains("per_vertex"));
        }
        other => panic!("expected a typed infeasibility, got {other:?}"),
    }
}

#[test]
fn impossible_region_is_a_typed_infeasibility() {
    let (d, m) = load();
    let dp = synth::design_problems(d, m, &SynthOptions::default()).unwrap();
    let mut spec = dp.controller.clone();
    // Poles of a sampled mechanical system at 0.1 ± 0.05 (decay ≥ 200 1/s with |u| bounded by the LQR) are out of reach
    // with a common Y: a disc far left of every achievable closed loop … use a disc on the negative real axis.
    spec.regions = vec![Some(Disc {
        sigma: -0.6,
        rho: 0.05,
    })];
    spec.name = "impossible".into();
    let opts = SynthOptions::default();
    match synthesize_controller(&dp.plant, &spec, m.ts, &opts.settings, &opts.tol) {
        Err(SynthError::Infeasible {
            problem,
            status,
            relax,
            ..
        }) => {
            assert_eq!(problem, "impossible");
            assert!(
                status.contains("infeasible") || status.contains("numerical"),
                "{status}"
            );
            assert!(relax.contains("polya_r"));
        }
        Err(e) => panic!("expected Infeasible, got {e}"),
        Ok(c) => panic!(
            "an impossible region was solved: certified = {}",
            c.certificate.certified
        ),
    }
}

/// Polya's relaxation is what makes the shifting design feasible (Sec. 5.3):
/// the standard pairwise form with four regions is infeasible, Polya r = 3
/// is certified; for the RUIO both are feasible and Polya's γ_o is not larger.
#[test]
fn polya_is_less_conservative_on_the_tiago() {
    let (d, m) = load();
    let opts = SynthOptions {
        controller_relaxation: Some(Relaxation::Pairwise),
        ruio_relaxation: Some(Relaxation::Pairwise),
        ..SynthOptions::default()
    };
    let dp = synth::design_problems(d, m, &opts).unwrap();
    match synthesize_controller(&dp.plant, &dp.controller, m.ts, &opts.settings, &opts.tol) {
        Err(SynthError::Infeasible {
            problem,
            formulation,
            ..
        }) => {
            assert_eq!(problem, "shifting");
            assert!(formulation.contains("pairwise"), "{formulation}");
        }
        Err(e) => panic!("unexpected error {e}"),
        Ok(c) => {
            // If a future model makes it feasible, Polya must still not be worse.
            assert!(output().controller.gamma <= c.gamma * (1.0 + 1e-6));
        }
    }
    let std = synthesize_ruio(&dp.plant, &dp.ruio, &opts.settings, &opts.tol).unwrap();
    std.require_certified().unwrap();
    let polya = &output().ruio;
    assert!(
        polya.gamma <= std.gamma * (1.0 + 1e-5),
        "Polya γ_o {} > standard γ_o {}",
        polya.gamma,
        std.gamma
    );
}

/// gains.yaml is a ROS 2 parameter file (`<node>: ros__parameters: …`, each
/// matrix a flat row-major double array with `_rows`/`_cols`) that parses
/// back to the gain set's numbers bit for bit.
#[test]
fn ros2_yaml_parses_back_bit_for_bit() {
    let g = &output().gains;
    let text = synth::ros2::to_ros2_yaml(g, "head_controller");
    let y: serde_yaml::Value = serde_yaml::from_str(&text).expect("valid YAML");
    let p = &y["head_controller"]["ros__parameters"];
    assert!(p.is_mapping());
    let mat = |map: &serde_yaml::Value, key: &str| -> Vec<Vec<f64>> {
        let flat: Vec<f64> = map[key]
            .as_sequence()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let rows = map[format!("{key}_rows").as_str()].as_u64().unwrap() as usize;
        let cols = map[format!("{key}_cols").as_str()].as_u64().unwrap() as usize;
        assert_eq!(flat.len(), rows * cols);
        flat.chunks(cols).map(<[f64]>::to_vec).collect()
    };
    assert_eq!(p["plant"]["ts"].as_f64().unwrap(), g.plant.ts);
    assert_eq!(mat(&p["plant"], "C"), g.plant.c);
    for n in 0..4 {
        assert_eq!(mat(&p["plant"], &format!("B_{n}")), g.plant.b[n]);
        assert_eq!(mat(&p["observer"], &format!("N_{n}")), g.observer.n[n]);
        assert_eq!(mat(&p["observer"], &format!("G_{n}")), g.observer.g[n]);
        for m in 0..4 {
            assert_eq!(
                mat(&p["controller"], &format!("K_{n}_{m}")),
                g.controller.k[n][m]
            );
        }
        assert_eq!(
            mat(&p["static_slow"], &format!("S_{n}")),
            g.static_controllers[1].s[n]
        );
    }
    let sig: Vec<f64> = p["controller"]["region_sigma"]
        .as_sequence()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(
        sig,
        g.controller
            .regions
            .iter()
            .map(|d| d.sigma)
            .collect::<Vec<_>>()
    );
    // every number of a double array is written with a decimal point (ROS 2 would read "1" as an integer)
    for line in text
        .lines()
        .filter(|l| l.contains(": [") && !l.contains('"'))
    {
        let inner = &line[line.find('[').unwrap() + 1..line.rfind(']').unwrap()];
        for tok in inner.split(", ").filter(|t| !t.is_empty()) {
            assert!(
                tok.contains('.'),
                "`{tok}` in `{line}` has no decimal point"
            );
        }
    }
}

/// ROS 2's parameter rules, checked independently of serde's typing: every
/// leaf under `ros__parameters` is a scalar (bool, integer, double, string) or a
/// non-empty array of one such type; names are `[A-Za-z_][A-Za-z0-9_]*`;
/// every double token is a YAML 1.1 float (as PyYAML and ROS 2 read it: a point,
/// and a signed exponent if any). Checked on the head's gains and on the same
/// gains with no shifting (the case that wrote `shifting_names: []`).
#[test]
fn ros2_yaml_follows_ros2_parameter_rules() {
    #[derive(Debug, PartialEq, Clone, Copy)]
    enum Kind {
        Bool,
        Int,
        Double,
        Str,
    }
    fn scalar_kind(v: &serde_yaml::Value) -> Option<Kind> {
        match v {
            serde_yaml::Value::Bool(_) => Some(Kind::Bool),
            serde_yaml::Value::Number(n) if n.is_f64() => Some(Kind::Double),
            serde_yaml::Value::Number(_) => Some(Kind::Int),
            serde_yaml::Value::String(_) => Some(Kind::Str),
            _ => None,
        }
    }
    fn check(path: &str, v: &serde_yaml::Value, leaves: &mut usize) {
        match v {
            serde_yaml::Value::Mapping(m) => {
                for (k, v) in m {
                    let k = k.as_str().expect("string keys");
                    let ok = k.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_')
                        && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
                    assert!(ok, "{path}.{k}: not a ROS 2 parameter name");
                    check(&format!("{path}.{k}"), v, leaves);
                }
            }
            serde_yaml::Value::Sequence(items) => {
                assert!(!items.is_empty(), "{path}: empty array (ROS 2 refuses it)");
                let kinds: Vec<Option<Kind>> = items.iter().map(scalar_kind).collect();
                assert!(kinds[0].is_some(), "{path}: array of non-scalars");
                assert!(
                    kinds.iter().all(|k| *k == kinds[0]),
                    "{path}: mixed array {kinds:?}"
                );
                *leaves += 1;
            }
            other => {
                assert!(
                    scalar_kind(other).is_some(),
                    "{path}: {other:?} is not a ROS 2 parameter value"
                );
                *leaves += 1;
            }
        }
    }
    let yaml11_float = |t: &str| -> bool {
        let t = t.strip_prefix(['-', '+']).unwrap_or(t);
        if matches!(t, ".nan" | ".inf") {
            return true;
        }
        let (mant, exp) = match t.find(['e', 'E']) {
            Some(p) => (&t[..p], Some(&t[p + 1..])),
            None => (t, None),
        };
        let mant_ok = mant.contains('.')
            && mant.chars().all(|c| c.is_ascii_digit() || c == '.')
            && mant.chars().any(|c| c.is_ascii_digit());
        let exp_ok = exp.is_none_or(|e| {
            e.len() > 1 && e.starts_with(['+', '-']) && e[1..].chars().all(|c| c.is_ascii_digit())
        });
        mant_ok && exp_ok
    };

    let mut unshifted = output().gains.clone();
    unshifted.controller.shifting.names.clear();
    unshifted.controller.shifting.min.clear();
    unshifted.controller.shifting.max.clear();
    for (what, g) in [("head", &output().gains), ("no shifting", &unshifted)] {
        let text = synth::ros2::to_ros2_yaml(g, "head_controller");
        let y: serde_yaml::Value = serde_yaml::from_str(&text).expect("valid YAML");
        let p = &y["head_controller"]["ros__parameters"];
        let mut leaves = 0;
        check("ros__parameters", p, &mut leaves);
        assert!(leaves > 50, "{what}: only {leaves} parameters");
        assert_eq!(
            p["controller"]["n_shifting"].as_u64(),
            Some(g.controller.shifting.names.len() as u64),
            "{what}"
        );
        assert_eq!(
            p["controller"].get("shifting_names").is_some(),
            !g.controller.shifting.names.is_empty(),
            "{what}: shifting_names present iff non-empty"
        );
        // every number token of a double array or a double scalar reads as a YAML 1.1 float
        for line in text
            .lines()
            .filter(|l| !l.contains('"') && !l.trim_start().starts_with('#'))
        {
            let Some((key, value)) = line.split_once(": ") else {
                continue;
            };
            let key = key.trim();
            let is_int_key = key.starts_with("n_")
                || key.ends_with("_rows")
                || key.ends_with("_cols")
                || key == "seed";
            let tokens: Vec<&str> = match value.strip_prefix('[') {
                Some(inner) => inner.trim_end_matches(']').split(", ").collect(),
                None if value == "true" || value == "false" || is_int_key => continue,
                None => vec![value],
            };
            for t in tokens {
                assert!(
                    yaml11_float(t),
                    "{what}: `{t}` in `{line}` is not a YAML 1.1 float"
                );
            }
        }
    }
}

/// Records which backend produced each solve's outcome.
#[derive(Default)]
struct Backends(std::sync::Mutex<Vec<(String, lmi_core::Backend, String)>>);

impl lmi_core::SolveObserver for Backends {
    fn iteration(&self, _problem: &str, _it: &lmi_core::Iteration) {}
    fn finished(&self, problem: &str, outcome: &lmi_core::SolveResult) {
        self.0.lock().unwrap().push((
            problem.to_string(),
            outcome.stats().backend,
            outcome.to_string(),
        ));
    }
}

/// The Schur-complement backend on the head, alone and as `Auto`: every
/// problem solved by it (no fallback to Clarabel), certified by the same
/// verification, and γ_o, γ_c and the static controllers' γ within 1e-4
/// relative of Clarabel's.
#[test]
fn schur_backend_certifies_the_head_with_clarabels_gammas() {
    let (d, m) = load();
    let mut clarabel = SynthOptions::default();
    clarabel.settings.backend = lmi_core::Backend::Clarabel;
    let reference = synth::synthesize(d, m, provenance(), &clarabel).expect("Clarabel synthesis");
    for backend in [lmi_core::Backend::Schur, lmi_core::Backend::Auto] {
        schur_on_the_head(backend, &reference);
    }
}

fn schur_on_the_head(backend: lmi_core::Backend, reference: &SynthOutput) {
    let (d, m) = load();
    let seen = std::sync::Arc::new(Backends::default());
    let mut opts = SynthOptions::default();
    opts.settings.backend = backend;
    opts.settings.observer = Some(lmi_core::Observer(seen.clone()));
    let out = synth::synthesize(d, m, provenance(), &opts).expect("synthesis");
    out.require_certified().expect("every problem certified");
    let seen = seen.0.lock().unwrap();
    assert!(seen.len() >= 4, "{backend}: {seen:?}");
    for (p, b, s) in seen.iter() {
        assert_eq!(*b, lmi_core::Backend::Schur, "{backend}: {p}: {s}");
    }
    let (g, c) = (&out.gains, &reference.gains);
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(
        rel(g.observer.gamma, c.observer.gamma) < 1e-4,
        "γ_o {} vs {}",
        g.observer.gamma,
        c.observer.gamma
    );
    assert!(
        rel(g.controller.gamma, c.controller.gamma) < 1e-4,
        "γ_c {} vs {}",
        g.controller.gamma,
        c.controller.gamma
    );
    for (a, b) in g.static_controllers.iter().zip(&c.static_controllers) {
        assert!(
            rel(a.gamma, b.gamma) < 1e-4,
            "{}: {} vs {}",
            a.name,
            a.gamma,
            b.gamma
        );
    }
}
