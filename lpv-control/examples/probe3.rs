#![allow(missing_docs, clippy::print_stdout)]
use lpv_control::runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_control::runtime::{self, ControlLaw, RuntimeData, RuntimeModel};
use lpv_control::scenario::Scenario;
use lpv_control::sim::{joint_box, simulate, ControllerKind, Setup, SimOptions};
use lpv_model::{Design, LpvModel};

fn main() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).unwrap();
    let lpv = LpvModel::from_design(&design).unwrap();
    let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
    let scen = Scenario::from_file(
        format!("{root}/scenarios/t2_variant.toml"),
        &joint_box(&design),
    )
    .unwrap();
    let mode = std::env::args().nth(1).unwrap_or_default();
    let t0 = std::time::Instant::now();
    if mode == "step" {
        let model = RuntimeModel::from_lpv(&gains, &lpv, ControlLaw::Shifting).unwrap();
        let mut data = RuntimeData::new(&model);
        let n = 2_000_000;
        let mut s = 0.0;
        for k in 0..n {
            let t = (k % 64) as f64 * 0.01;
            let y = [
                0.3 * (2.0 * t).cos(),
                0.5 * (0.7 * t).sin(),
                0.2 * (1.3 * t).sin(),
            ];
            s += runtime::step(&model, &mut data, &y, &[0.6, 0.3])[0];
        }
        println!("step {:?} per call ({s})", t0.elapsed() / n);
    } else {
        let reps = 20;
        for _ in 0..reps {
            let r = simulate(
                Setup {
                    design: &design,
                    lpv: &lpv,
                    gains: &gains,
                },
                &scen,
                ControllerKind::Complete,
                &SimOptions::default(),
            )
            .unwrap();
            std::hint::black_box(r.metrics.rmse_deg[0]);
        }
        println!("scenario {:?} per run", t0.elapsed() / reps);
    }
}
