#![allow(missing_docs, clippy::print_stdout)]
use lpv_control::runtime::reference_gains::{reference_gains, ReferenceOptions};
use lpv_control::scenario::Scenario;
use lpv_control::sim::{joint_box, simulate, ControllerKind, MeasurementFault, Setup, SimOptions};
use lpv_model::{Design, LpvModel};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let design = Design::from_file(format!("{root}/designs/tiago_head.toml")).unwrap();
    let lpv = LpvModel::from_design(&design).unwrap();
    let gains = reference_gains(&design, &lpv, &ReferenceOptions::default()).unwrap();
    let text = std::fs::read_to_string(&args[1]).unwrap();
    let scen = Scenario::from_toml_str(&text, "x", &joint_box(&design)).unwrap();
    let kind: ControllerKind = args[2].parse().unwrap();
    let cols: Vec<&str> = args[3].split(',').collect();
    let every: usize = args.get(4).map(|s| s.parse().unwrap()).unwrap_or(100);
    let mut opt = SimOptions::default();
    if let Ok(v) = std::env::var("FAULT") {
        let p: Vec<f64> = v.split(',').map(|x| x.parse().unwrap()).collect();
        opt.faults.push(MeasurementFault {
            start: p[0],
            end: p[1],
            output: p[2] as usize,
            value: f64::NAN,
        });
    }
    if let Ok(v) = std::env::var("X0") {
        opt.initial_estimate = Some(v.split(',').map(|x| x.parse().unwrap()).collect());
    }
    let r = simulate(
        Setup {
            design: &design,
            lpv: &lpv,
            gains: &gains,
        },
        &scen,
        kind,
        &opt,
    )
    .unwrap();
    println!("t {}", cols.join(" "));
    for k in (0..r.trace.rows).step_by(every) {
        let vals: Vec<String> = cols
            .iter()
            .map(|c| format!("{:.5}", r.trace.at(k, c).unwrap()))
            .collect();
        println!("{:.2} {}", r.trace.at(k, "t").unwrap(), vals.join(" "));
    }
    println!("{:?}", r.metrics);
}
