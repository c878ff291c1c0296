//! The a-posteriori checks of a solved RUIO: decoupling and poles at the
//! vertices, and measurements inside the polytope.

use super::{unknown_input_matrix, RuioDesign, RuioSpec};
use crate::common::{Measurement, PlantData};
use crate::linalg;
use lpv_runtime::gains::Margin;
use nalgebra::DMatrix;

/// Normalised interior sample points of a box of `np` parameters: the
/// centre, the mid-edges and a 5-point grid per axis (0.1 … 0.9).
pub(crate) fn interior_points(np: usize) -> Vec<Vec<f64>> {
    let levels = [0.1, 0.3, 0.5, 0.7, 0.9];
    let mut pts = vec![];
    let total = levels.len().pow(np as u32);
    for mut k in 0..total {
        let mut p = Vec::with_capacity(np);
        for _ in 0..np {
            p.push(levels[k % levels.len()]);
            k /= levels.len();
        }
        pts.push(p);
    }
    pts
}

/// Steady-state covariance `Σ = N Σ Nᵀ + W` of a Schur-stable N (Kronecker solve).
pub(crate) fn dlyap(n: &DMatrix<f64>, w: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let k = n.nrows();
    let nn = n.kronecker(n);
    let lhs = DMatrix::<f64>::identity(k * k, k * k) - nn;
    let rhs = DMatrix::from_column_slice(k * k, 1, w.as_slice());
    let sol = lhs.lu().solve(&rhs)?;
    let s = DMatrix::from_column_slice(k, k, sol.as_slice());
    Some((&s + s.transpose()) * 0.5)
}

/// Pole checks and measurements of a solved RUIO (fills the certificate).
pub(crate) fn check_ruio(plant: &PlantData, spec: &RuioSpec, d: &mut RuioDesign) {
    let h = plant.a.len();
    let nx = plant.nx();
    let eye = DMatrix::<f64>::identity(nx, nx);
    let cert = &mut d.certificate;
    let r: Vec<DMatrix<f64>> = plant
        .b
        .iter()
        .map(|b| unknown_input_matrix(b, &spec.unknown_input))
        .collect();
    let rel = |m: &DMatrix<f64>, of: &DMatrix<f64>| {
        if of.ncols() == 0 {
            0.0
        } else {
            linalg::norm2(m) / linalg::norm2(of).max(f64::MIN_POSITIVE)
        }
    };
    // Decoupling at every vertex (Eq. 19b in original coordinates), relative to ‖R_n‖.
    for (n, r_n) in r.iter().enumerate() {
        let res = rel(&((&eye + &d.e[n] * &plant.c) * r_n), r_n);
        cert.pole_checks.push(Margin {
            label: format!(
                "decoupling ‖(I + E_{0} C) R_{0}‖/‖R_{0}‖ at vertex {0}",
                n + 1
            ),
            value: res,
            ok: res < 1e-6,
        });
    }
    // Eigenvalues of every N_n inside the observer disc.
    for n in 0..h {
        let ev = linalg::eigenvalues(&d.n[n]);
        let rho = ev.iter().map(|z| z.norm()).fold(0.0, f64::max);
        if let Some(disc) = spec.region {
            let exc = ev
                .iter()
                .map(|&z| linalg::disc_excess(z, disc.sigma, disc.rho))
                .fold(f64::NEG_INFINITY, linalg::nan_max);
            cert.pole_checks.push(Margin {
                label: format!("eig(N_{}) in observer disc (max |z − σ_o| − ρ_o)", n + 1),
                value: exc,
                ok: exc < 0.0,
            });
        }
        cert.pole_checks.push(Margin {
            label: format!("spectral radius of N_{}", n + 1),
            value: rho,
            ok: rho < 1.0,
        });
    }
    // Interior of the polytope: decoupling residual and N(μ) poles (measured, not certified).
    let np = plant.n_params();
    let mut worst_dec = 0.0f64;
    let mut worst_dec_at = vec![];
    let mut worst_rho = 0.0f64;
    let mut worst_exc = f64::NEG_INFINITY;
    for t in interior_points(np) {
        let mu = linalg::box_weights(&t);
        let e_mu = linalg::combine(&mu, &d.e);
        let r_mu = linalg::combine(&mu, &r);
        let n_mu = linalg::combine(&mu, &d.n);
        let res = rel(&((&eye + e_mu * &plant.c) * &r_mu), &r_mu);
        if res > worst_dec {
            worst_dec = res;
            worst_dec_at = t.clone();
        }
        let ev = linalg::eigenvalues(&n_mu);
        worst_rho = worst_rho.max(ev.iter().map(|z| z.norm()).fold(0.0, f64::max));
        if let Some(disc) = spec.region {
            worst_exc = worst_exc.max(
                ev.iter()
                    .map(|&z| linalg::disc_excess(z, disc.sigma, disc.rho))
                    .fold(f64::NEG_INFINITY, linalg::nan_max),
            );
        }
    }
    let centre = vec![0.5; np];
    let mu_c = linalg::box_weights(&centre);
    let r_c = linalg::combine(&mu_c, &r);
    let res_c = rel(
        &((&eye + linalg::combine(&mu_c, &d.e) * &plant.c) * &r_c),
        &r_c,
    );
    let mut diag = vec![
        Measurement::new(
            "decoupling residual ‖(I + E(μ)C)R(μ)‖/‖R(μ)‖ at the polytope centre",
            res_c,
            "relative; 0 at the vertices",
        ),
        Measurement::new(
            "decoupling residual ‖(I + E(μ)C)R(μ)‖/‖R(μ)‖, worst on the interior grid",
            worst_dec,
            &format!("relative; at normalised Φ = {worst_dec_at:?}"),
        ),
        Measurement::new(
            "spectral radius of N(μ) = Σ μ_n N_n, worst on the interior grid",
            worst_rho,
            "",
        ),
    ];
    if spec.region.is_some() {
        diag.push(Measurement::new(
            "eig(N(μ)) outside the observer disc by, worst on the interior grid (negative: inside)",
            worst_exc,
            "max |z − σ_o| − ρ_o",
        ));
    }
    // Noise gains at each vertex: steady-state estimation error std.
    for n in 0..h {
        let lrl = &d.l[n] * &spec.r_o * d.l[n].transpose();
        let ere = &d.e[n] * &spec.r_o * d.e[n].transpose();
        let p_n = &eye + &d.e[n] * &plant.c;
        let pqp = &p_n * &spec.q_o * p_n.transpose();
        // The steady-state error covariance Σ + E R_o Eᵀ, Σ = N Σ Nᵀ + W.
        let both = &lrl + &pqp;
        for (w, what, unit) in [
            (&lrl, "sensor noise R_o", "per state [q̇ (rad/s)…, q (rad)…]"),
            (&both, "sensor and process noise (R_o, Q_o)", "per state"),
        ] {
            if let Some(sig) = dlyap(&d.n[n], w) {
                let cov = sig + &ere;
                let std: Vec<f64> = (0..nx).map(|i| cov[(i, i)].max(0.0).sqrt()).collect();
                diag.push(Measurement::vector(
                    &format!("estimation error std from {what}, vertex {}", n + 1),
                    &std,
                    unit,
                ));
            }
        }
        let gmax = linalg::max_abs(&d.e[n]).max(linalg::max_abs(&d.l[n]));
        diag.push(Measurement::new(
            &format!("largest |entry| of E_{0}, L_{0}", n + 1),
            gmax,
            "",
        ));
    }
    cert.pole_checks
        .extend(diag.iter().flat_map(Measurement::to_margins));
    d.diagnostics = diag;
    cert.certified = cert.certified && cert.pole_checks.iter().all(|m| m.ok);
}
