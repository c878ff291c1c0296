#![allow(missing_docs, clippy::print_stdout)]
use lpv_control::synth::{self, *};
use lpv_model::{Design, LpvModel};
fn main() {
    let p = std::env::args().nth(1).unwrap();
    let design = Design::from_file(&p).unwrap();
    let model = LpvModel::from_design(&design).unwrap();
    let opts = SynthOptions::default();
    let dp = synth::design_problems(&design, &model, &opts).unwrap();
    println!("regions {:?}", dp.controller.regions);
    for (nm, sc, rel, bound) in [
        ("auto/polya", ControllerScaling::Auto, dp.controller.relaxation, CostBound::LambdaMax),
        ("auto/trace", ControllerScaling::Auto, dp.controller.relaxation, CostBound::Trace),
    ] {
        let mut s = dp.controller.clone();
        s.scaling = sc; s.relaxation = rel; s.bound = bound;
        if nm == "auto/noregion" { s.regions = vec![None]; }
        let r = synthesize_controller(&dp.plant, &s, dp.ts, &opts.settings, &opts.tol);
        match r { Ok(c) => println!("{nm}: ok gamma {:e} cert {}", c.gamma, c.certificate.certified), Err(e) => println!("{nm}: {e}") }
    }
}
