//! `lmi-core` alone on an LPV problem that is not a robot: gain-scheduled
//! state feedback for a mass–spring–damper whose stiffness varies in a known
//! range, with every frozen closed loop's poles in a disc.
//!
//!   m ẍ + c ẋ + k(t) x = u,   k(t) ∈ [k_min, k_max],   x = [position, velocity].
//!
//! The two stiffness extremes are the polytope's vertices; each is discretised
//! (ZOH, Ts), and the discrete plant is A(μ) = Σ μ_i A_i, B(μ) = Σ μ_i B_i
//! (μ on the simplex). The gain is scheduled the same way, u = −K(μ) x with
//! K(μ) = (Σ μ_j W_j) Y⁻¹ and one common Y ≻ 0 (quadratic stabilisation), so
//! the closed loop A(μ)Y − B(μ)W(μ) = Σ_ij μ_i μ_j (A_i Y − B_i W_j) is a
//! double sum over vertices. The disc LMI (Chilali et al.) of every pair, made
//! sufficient on the whole simplex by Polya's relaxation of degree r, puts
//! the poles of every frozen A(μ) − B(μ) K(μ) in the disc |z − σ| < ρ. Among
//! the feasible gains we take the ones of least effort: Y ≽ I and
//! W_j Y⁻¹ W_jᵀ ≤ t, minimising t.
//!
//! The example prints the constraint inspection, solves with Clarabel,
//! verifies every constraint with lmi-core's own eigen-decompositions, and
//! checks the closed-loop poles independently with nalgebra: at each vertex,
//! and on a grid of μ between them. Exits non-zero if a check fails.
//!
//! Run: `cargo run --release --example custom_lmi`.

#![allow(clippy::print_stdout)]

use lmi_core::{
    polya_pair_sums, sym_block, Category, Problem, Region, SolveResult, SolverSettings,
    VerifyTolerances, STAR,
};
use nalgebra::DMatrix;

type Error = Box<dyn std::error::Error>;

const MASS: f64 = 1.0; // kg
const DAMPING: f64 = 0.4; // N·s/m
const K_RANGE: [f64; 2] = [1.0, 25.0]; // N/m
const TS: f64 = 0.05; // s
const DISC: (f64, f64) = (0.75, 0.2); // centre σ, radius ρ
const POLYA_R: usize = 3;
const DISC_MARGIN: f64 = 1e-3; // the disc LMIs are imposed as F ≼ −ε I

/// ZOH discretisation of ẋ = A x + B u: exp([[A, B], [0, 0]] Ts).
fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, ts: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(a);
    aug.view_mut((0, n), (n, m)).copy_from(b);
    let e = (aug * ts).exp();
    (e.view((0, 0), (n, n)).into(), e.view((0, n), (n, m)).into())
}

/// The discrete vertex system of stiffness k.
fn plant(k: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -k / MASS, -DAMPING / MASS]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0 / MASS]);
    zoh(&a, &b, TS)
}

/// Largest distance of the eigenvalues of `m` (nalgebra's Schur) from σ.
fn worst_pole_distance(m: &DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|z| (z.re - DISC.0).hypot(z.im))
        .fold(0.0, f64::max)
}

fn main() -> Result<(), Error> {
    let vertices: Vec<_> = K_RANGE.iter().map(|&k| plant(k)).collect();
    let h = vertices.len();
    let disc = Region::Disc {
        center: DISC.0,
        radius: DISC.1,
    };
    for (i, (a, _)) in vertices.iter().enumerate() {
        println!(
            "vertex {i} (k = {} N/m): open-loop poles at distance {:.4} from the disc centre",
            K_RANGE[i],
            worst_pole_distance(a)
        );
    }

    // Variables: a common Y, one W_j per vertex, the effort bound t.
    let mut p = Problem::new();
    let y = p.sym("Y", 2);
    let w: Vec<_> = (0..h).map(|j| p.full(&format!("W{j}"), 1, 2)).collect();
    let t = p.scalar("t");
    // Polya sums over I+(r, h) of the disc LMI of the pair (i, j):
    // L ⊗ Y + M ⊗ Z_ij + Mᵀ ⊗ Z_ijᵀ with Z_ij = A_i Y − B_i W_j.
    let sums = polya_pair_sums(POLYA_R, h, |i, j| {
        let (a, b) = &vertices[i];
        disc.lmi(&y, &(a * &y - b * &w[j]))
    })?;
    for s in &sums {
        let label = format!("disc, Polya {} ({} terms)", s.label(), s.terms);
        // A margin well above the solver's accuracy keeps the poles strictly inside.
        let lmi = s.expr.clone().negdef().with_margin(DISC_MARGIN);
        p.add(lmi, label, Category::PolePlacement)?;
    }
    for (j, wj) in w.iter().enumerate() {
        let effort = sym_block![[t.clone(), wj.clone()], [STAR, y.clone()]]?;
        p.add(
            effort.posdef(),
            format!("effort W{j} Y^-1 W{j}' <= t"),
            Category::MainLmi,
        )?;
    }
    p.add(
        (&y - DMatrix::identity(2, 2)).posdef(),
        "Y >= I",
        Category::Definition,
    )?;
    p.minimize(&t)?;
    println!(
        "\nproblem (Polya degree r = {POLYA_R} over {h} vertices):\n{}",
        p.inspect()
    );

    let sol = match p.solve(&SolverSettings::default())? {
        SolveResult::Solved(sol) => sol,
        other => return Err(format!("no solution: {other}").into()),
    };
    let report = p.verify(&sol, &VerifyTolerances::default())?;
    println!("verification (lmi-core, own eigen-decompositions):\n{report}\n");
    if !report.passed() {
        return Err("a constraint failed verification".into());
    }

    let y_inv = sol
        .value(&y)?
        .try_inverse()
        .ok_or("the solution's Y is singular")?;
    let k: Vec<DMatrix<f64>> = w
        .iter()
        .map(|wj| Ok(sol.value(wj)? * &y_inv))
        .collect::<Result<_, lmi_core::Error>>()?;
    println!(
        "effort bound t = {:.4} (W_j Y^-1 W_j' <= t, Y >= I)",
        sol.scalar(&t)?
    );

    // Independent check with nalgebra: each vertex loop A_i − B_i K_i, and the
    // interpolated loop A(μ) − B(μ) K(μ) on a grid of μ.
    let mut ok = true;
    for (i, (a, b)) in vertices.iter().enumerate() {
        let d = worst_pole_distance(&(a - b * &k[i]));
        ok &= d < DISC.1;
        println!(
            "vertex {i}: K = [{:.3}, {:.3}], closed-loop poles at most {d:.4} from {} (radius {})",
            k[i][(0, 0)],
            k[i][(0, 1)],
            DISC.0,
            DISC.1
        );
    }
    let mut worst: f64 = 0.0;
    for s in 0..=20 {
        let mu = f64::from(s) / 20.0;
        let mix = |x: &DMatrix<f64>, y: &DMatrix<f64>| x * (1.0 - mu) + y * mu;
        let a = mix(&vertices[0].0, &vertices[1].0);
        let b = mix(&vertices[0].1, &vertices[1].1);
        worst = worst.max(worst_pole_distance(&(&a - &b * mix(&k[0], &k[1]))));
    }
    ok &= worst < DISC.1;
    println!("scheduled loop on 21 values of mu: poles at most {worst:.4} from the centre");
    // Not certified, for information: the exact ZOH plant at intermediate k
    // (ZOH is not affine in k) with the gain scheduled by k's position.
    let mut exact: f64 = 0.0;
    for s in 0..=20 {
        let mu = f64::from(s) / 20.0;
        let (a, b) = plant(K_RANGE[0] + mu * (K_RANGE[1] - K_RANGE[0]));
        exact = exact.max(worst_pole_distance(
            &(&a - &b * (&k[0] * (1.0 - mu) + &k[1] * mu)),
        ));
    }
    println!(
        "(information) exact ZOH plant at 21 stiffnesses: poles at most {exact:.4} from the centre"
    );
    if !ok {
        return Err("a closed-loop pole lies outside the disc".into());
    }
    println!("certified: every LMI verified, every checked closed-loop pole inside the disc");
    Ok(())
}
