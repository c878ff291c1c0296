#![allow(missing_docs, clippy::print_stdout)]
use lpv_control::runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_control::scenario::Scenario;
use lpv_control::sim::{joint_box, simulate, ControllerKind, Setup, SimOptions};
use lpv_model::{Design, LpvModel};

fn main() {
    if std::env::var("TIMING").is_ok() {
        timing();
        return;
    }
    let args: Vec<String> = std::env::args().collect();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).unwrap();
    let lpv = LpvModel::from_design(&design).unwrap();
    println!(
        "phi bounds {:?} {:?}",
        lpv.polytope.lower(),
        lpv.polytope.upper()
    );
    let t0 = std::time::Instant::now();
    let gains = if args.get(1).map(|s| s.as_str()) == Some("ruio") {
        let mut g = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
        let opts = lpv_control::synth::SynthOptions::default();
        let dp = lpv_control::synth::design_problems(&design, &lpv, &opts).unwrap();
        let r = lpv_control::synth::synthesize_ruio(&dp.plant, &dp.ruio, &opts.settings, &opts.tol);
        match r {
            Ok(r) => {
                println!(
                    "ruio gamma {} certified {}",
                    r.gamma, r.certificate.certified
                );
                for m in &r.diagnostics {
                    println!("  diag {:?}", m);
                }
                let rows = |v: &Vec<nalgebra::DMatrix<f64>>| {
                    v.iter()
                        .map(lpv_control::gains::from_dmatrix)
                        .collect::<Vec<_>>()
                };
                g.observer.e = rows(&r.e);
                g.observer.n = rows(&r.n);
                g.observer.g = rows(&r.g);
                g.observer.l = rows(&r.l);
            }
            Err(e) => {
                println!("ruio failed: {e}");
            }
        }
        g
    } else if args.get(1).map(|s| s.as_str()) == Some("synth") {
        let prov = lpv_control::gains::Provenance {
            lpvkit_version: "x".into(),
            design_hash: "".into(),
            design_file: "".into(),
        };
        let out = lpv_control::synth::synthesize(&design, &lpv, prov, &Default::default()).unwrap();
        out.gains
    } else {
        {
            let mut o = ReferenceOptions::default();
            if let Ok(v) = std::env::var("DEC") {
                o.decoupling = v.parse().unwrap();
            }
            reference_gains(&design, &lpv, &o).unwrap()
        }
    };
    println!("gains in {:?}", t0.elapsed());
    for (v, n) in gains.observer.n.iter().enumerate() {
        let m = lpv_control::gains::to_dmatrix(n).unwrap();
        let ev: Vec<f64> = m.complex_eigenvalues().iter().map(|z| z.norm()).collect();
        let l = lpv_control::gains::to_dmatrix(&gains.observer.l[v]).unwrap();
        let e = lpv_control::gains::to_dmatrix(&gains.observer.e[v]).unwrap();
        println!(
            "obs vertex {v}: |eig N| {ev:.4?}, max|L| {:.3e}, max|E| {:.3e}",
            l.amax(),
            e.amax()
        );
    }
    println!("K[0][3] {:?}", gains.controller.k[0][3]);
    println!("K[0][0] {:?}", gains.controller.k[0][0]);
    let scen_name = args.get(2).cloned().unwrap_or("t1_steps".into());
    let scen = Scenario::from_file(
        format!("{root}/scenarios/{scen_name}.toml"),
        &joint_box(&design),
    )
    .unwrap();
    for kind in ControllerKind::ALL {
        let t0 = std::time::Instant::now();
        let r = simulate(
            Setup {
                design: &design,
                lpv: &lpv,
                gains: &gains,
            },
            &scen,
            kind,
            &SimOptions::default(),
        );
        match r {
            Ok(r) => println!(
                "{:9} {:>8.1?}: rmse {:.3?} est {:?} sat {:?} maxtau {:.2} hard {:.2} psi_cl {} phi_cl {}",
                kind.name(), t0.elapsed(), r.metrics.rmse_deg, r.metrics.estimate_rmse, r.metrics.saturation_s, r.metrics.max_abs_tau, r.metrics.hard_stop_s, r.metrics.psi_clamped_steps, r.metrics.phi_clamped_steps
            ),
            Err(e) => println!("{:9}: error {e}", kind.name()),
        }
    }
}

#[allow(dead_code)]
pub fn timing() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).unwrap();
    let m = &design.robot.model;
    let mut d = robot_urdf::Data::new(m);
    let n = 200_000;
    let t0 = std::time::Instant::now();
    let mut s = 0.0;
    for k in 0..n {
        let q = [0.1 + k as f64 * 1e-7, 0.2];
        let a =
            robot_urdf::forward_dynamics(m, &mut d, &q, &[0.1, 0.2], &[0.3, 0.1], None).unwrap();
        s += a[0];
    }
    println!("forward_dynamics {:?}/call {s}", t0.elapsed() / n);
    let t0 = std::time::Instant::now();
    for k in 0..n {
        let q = [0.1 + k as f64 * 1e-7, 0.2];
        let a = robot_urdf::external_force_torques(
            m,
            &mut d,
            &q,
            2,
            &nalgebra::Vector3::new(0.047, 0.055, 0.0),
            &nalgebra::Vector3::new(0.0, 0.0, -9.81),
        )
        .unwrap();
        s += a[0];
    }
    println!("external {:?}/call {s}", t0.elapsed() / n);
    let t0 = std::time::Instant::now();
    for k in 0..n {
        let q = [0.1 + k as f64 * 1e-7, 0.2];
        let a = robot_urdf::gravity(m, &mut d, &q).unwrap();
        s += a[0];
    }
    println!("gravity {:?}/call {s}", t0.elapsed() / n);
    let lpv = LpvModel::from_design(&design).unwrap();
    let mut sch = lpv.scheduler();
    let mut phi = [0.0; 2];
    let t0 = std::time::Instant::now();
    for k in 0..n {
        let q = [0.1 + k as f64 * 1e-7, 0.2];
        sch.scheduling(&q, &[0.1, 0.2], &mut phi).unwrap();
        s += phi[0];
    }
    println!("scheduling {:?}/call {s}", t0.elapsed() / n);
}
