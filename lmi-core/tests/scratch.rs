mod common;
use common::*;
use lmi_core::*;
use nalgebra::DMatrix;

#[test]
fn scratch() {
    let (a, b) = double_integrator(0.1);
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::from_element(1, 1, 1.0);
    let (_, k_are) = dare(&a, &b, &q, &r);
    println!("free poles {:?} K {}", eig(&(&a - &b * &k_are)), k_are);
    for (center, radius) in [(0.6, 0.1), (0.8, 0.1), (0.9, 0.05)] {
    for trace in [true, false] {
    for margin in [0.0, 1e-7] {
    for chordal in [true, false] {
        let r_inv = r.clone().try_inverse().unwrap();
        let mut p = Problem::new();
        p.set_margin(margin).unwrap();
        let y = p.sym("Y", 2);
        let w = p.full("W", 1, 2);
        let lmi = sym_block![
            [-&y, &y * a.transpose() - w.t() * b.transpose(), &y * q.transpose(), w.t()],
            [STAR, -&y, 0, 0],
            [STAR, 0, eye(-1.0), 0],
            [STAR, 0, 0, -&r_inv],
        ].unwrap();
        p.add(lmi.negdef(), "32a", Category::MainLmi).unwrap();
        p.add(y.clone().posdef(), "Y > 0", Category::Definition).unwrap();
        let bound = if trace {
            let x = p.sym("X", 2);
            p.add(sym_block![[&x, eye(1.0)], [STAR, &y]].unwrap().posdef(), "b", Category::Definition).unwrap();
            x.trace()
        } else {
            let g = p.scalar("g");
            p.add(sym_block![[g.times_identity(2), eye(1.0)], [STAR, &y]].unwrap().posdef(), "b", Category::Definition).unwrap();
            g
        };
        p.minimize(&bound).unwrap();
        let z = &a * &y - &b * &w;
        p.add_region(&Region::Disc { center, radius }, &y, &z, "disc", Category::PolePlacement).unwrap();
        let mut s = SolverSettings::default();
        s.chordal_decomposition = chordal;
        let res = p.solve(&s).unwrap();
        let st = res.stats();
        let extra = if let Some(sol) = res.solution() {
            let k = sol.value(&w).unwrap() * sol.value(&y).unwrap().try_inverse().unwrap();
            format!("obj {:.6e} poles {:?} Y {:?}", sol.objective(), eig(&(&a - &b * &k)), sym_eig(&sol.value(&y).unwrap()))
        } else { String::new() };
        println!("c={center} r={radius} trace={trace} margin={margin} chordal={chordal}: {res} rp={:.1e} rd={:.1e} {extra}", st.primal_residual, st.dual_residual);
    }}}}
}
