//! The shifting controller of Eq. (28) on a block-structured plant, each
//! joint's ψ_i shifting its own block (see `docs/arms.md`, "Shifting on the
//! arms"), certified with a common Lyapunov matrix (Eqs. 32–34) or with one
//! per shifting vertex ([`super::vertex`]).

use super::blocks::{
    assembled_cert, assembled_design, block_margins, check_assembled, full_gains, gather, states,
    sub, sum_info, Block, BlockStructure,
};
use super::controller::{
    synthesize_controller, verify_controller, ControllerDesign, ControllerSpec, CostBound,
};
use super::error::SynthError;
use super::regions;
use super::vertex::{self, ShiftingLyapunov};
use super::PlantData;
use lmi_core::{SolverSettings, VerifyTolerances};
use lpv_runtime::gains::{Certificate, Margin};
use nalgebra::DMatrix;

/// The most vertex pairs `(m, m')` of the full-size law the vertex-Lyapunov
/// certificate checks one by one (`4^N`: N ≤ 8 joints); beyond, it relies
/// on the data being exactly block-diagonal.
pub const FULL_PAIRS_MAX: usize = 1 << 16;

/// Clarabel's feasibility and gap tolerances for the blocks of
/// [`synthesize_shifting_blocks`] (at most; tighter settings are kept).
pub const SHIFTING_BLOCK_TOL: f64 = 1e-10;

/// The shifting controller of Eq. (28) decomposed along `structure`, with
/// each joint's shifting parameter ψ_i scheduling only its own block (see
/// `docs/arms.md`, "Shifting on the arms").
///
/// `spec` is the full-size shifting problem (its `2^nΨ` regions are not
/// used; `region_spec.n_psi` must equal the number of inputs, one ψ per
/// joint, Eq. 30). Block `b` with inputs `I_b` is solved with its own
/// `2^|I_b|` shifting vertices and the regions Eq. (31) gives them
/// ([`regions::shifting_regions_by_vertex`] with `n_Ψ = |I_b|`; a
/// one-joint block has 2: the slow region at ψ_i = 0, the fast one at
/// ψ_i = 1). The full law has the `2^nΨ` vertex gains of Eq. (28) in its
/// usual order, `K_m = Σ_b K_{b, m_b}` scattered at the block's indices,
/// where `m_b` collects the bits of `m` at the inputs `I_b`. Since the
/// multilinear weights of Eq. (10) factor over the parameters,
/// `Σ_m ν_m(Ψ) K_m = Σ_b Σ_{m_b} ν_{b,m_b}(ψ_{I_b}) K_{b,m_b}`: the runtime's
/// blend over `2^nΨ` vertices is exactly each block scheduled on its own ψ.
///
/// With [`ShiftingLyapunov::Common`] (the paper's form) each block is
/// [`synthesize_controller`] at Clarabel tolerances of at most
/// [`SHIFTING_BLOCK_TOL`], certified at full size by the main LMIs
/// (32a)/(34a) at every one of the `2^nΨ` vertex gains and the bound (32b),
/// with the common block-diagonal `Y` ([`verify_controller`] on the
/// unmodified data, so the LQR bound and quadratic stability hold for any
/// ψ trajectory), and every block's own certificate, which includes its
/// pole-region LMIs (33)/(34b). With [`ShiftingLyapunov::Vertex`] each
/// block is [`vertex::synthesize_vertex_block`] (one `S` per shifting
/// vertex, a common slack `G`), certified by every block's certificate and
/// [`vertex::vertex_checks`] of the assembled law on the unmodified data at
/// all `4^nΨ` vertex pairs (up to [`FULL_PAIRS_MAX`]). In both cases the
/// returned `regions[m]` is the smallest disc holding the regions of the
/// blocks at vertex `m` (their span on the real axis); the full-size pole
/// checks test the assembled loops against it, and each block's sub-loop
/// against its own region.
#[allow(clippy::too_many_arguments)] // the common form's seven, and the Lyapunov form
pub fn synthesize_shifting_blocks(
    plant: &PlantData,
    spec: &ControllerSpec,
    region_spec: &regions::ShiftingRegionSpec,
    structure: &BlockStructure,
    ts: f64,
    settings: &SolverSettings,
    tol: &VerifyTolerances,
    lyapunov: ShiftingLyapunov,
) -> Result<ControllerDesign, SynthError> {
    structure.check(plant)?;
    let (nx, nu, _, _) = structure.dims;
    let n_psi = region_spec.n_psi;
    if n_psi != nu || spec.regions.len() != 1 << n_psi || spec.bound != CostBound::LambdaMax {
        return Err(SynthError::Input(format!(
            "{}: per-block shifting needs one shifting parameter per input ({nu}), 2^{nu} \
             shifting vertices and the λmax bound (32b); got {n_psi} parameters, {} vertices",
            spec.name,
            spec.regions.len()
        )));
    }
    let blocks = &structure.blocks;
    // Each block's regions, in its own shifting-vertex order.
    let block_regions = blocks
        .iter()
        .map(|b| {
            regions::shifting_regions_by_vertex(&regions::ShiftingRegionSpec {
                n_psi: b.inputs.len(),
                ..*region_spec
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    // The blocks' problems are thin (one Y for a slow and a fast region:
    // Y's condition number 1e3–1e4 on the arms), and at Clarabel's default
    // tolerances (1e-8) their solutions missed the LMI margin by ~1e-6;
    // 1e-10 costs a few iterations more on problems of ~90 rows.
    // The vertex form is solved at the caller's tolerances and centred
    // when its optimum fails the verification (vertex::GAMMA_BACKOFF).
    let settings = &match lyapunov {
        ShiftingLyapunov::Common => SolverSettings {
            tol_feas: settings.tol_feas.min(SHIFTING_BLOCK_TOL),
            tol_gap_abs: settings.tol_gap_abs.min(SHIFTING_BLOCK_TOL),
            tol_gap_rel: settings.tol_gap_rel.min(SHIFTING_BLOCK_TOL),
            ..settings.clone()
        },
        ShiftingLyapunov::Vertex => settings.clone(),
    };
    let t0 = std::time::Instant::now();
    let parts = structure.solve_each(|b, blk| {
        let bp = blk.plant(plant);
        let bs = ControllerSpec {
            regions: block_regions[b].iter().map(|r| Some(r.disc)).collect(),
            ..blk.controller_spec(spec, b)
        };
        match lyapunov {
            ShiftingLyapunov::Common => {
                synthesize_controller(&bp, &bs, ts, settings, tol).map(|d| (d, vec![]))
            }
            ShiftingLyapunov::Vertex => {
                vertex::synthesize_vertex_block(&bp, &bs, ts, settings, tol)
                    .map(|v| (v.design, v.s))
            }
        }
    })?;
    let (parts, block_s): (Vec<ControllerDesign>, Vec<Vec<DMatrix<f64>>>) =
        parts.into_iter().unzip();
    let solve_time = t0.elapsed().as_secs_f64();
    // m_b: the bits of the full vertex m at the block's inputs.
    let local = |b: &Block, m: usize| {
        b.inputs
            .iter()
            .enumerate()
            .map(|(j, &i)| ((m >> i) & 1) << j)
            .sum::<usize>()
    };
    let nk = 1usize << n_psi;
    // The full vertex gains [n][m], joint rows from each block's own vertex m_b.
    let g = full_gains(structure, &parts, (plant.a.len(), nk), local);
    // The disc spanning every block's region at vertex m.
    let hull: Vec<lpv_runtime::gains::Disc> = (0..nk)
        .map(|m| {
            let (mut left, mut right) = (f64::INFINITY, f64::NEG_INFINITY);
            for (b, regs) in blocks.iter().zip(&block_regions) {
                let d = regs[local(b, m)].disc;
                left = left.min(d.sigma - d.rho);
                right = right.max(d.sigma + d.rho);
            }
            regions::disc_from_span(left, right)
        })
        .collect();
    let gammas: Vec<f64> = parts.iter().map(|d| d.gamma).collect();
    let hull_spec = ControllerSpec {
        regions: hull.iter().map(|d| Some(*d)).collect(),
        ..spec.clone()
    };
    let formulation = format!(
        "{}, {}, each joint's ψ shifting its own block ({} vertex gains){}",
        super::controller::formulation_label(&hull_spec),
        structure.describe(),
        nk,
        match lyapunov {
            ShiftingLyapunov::Common => "",
            ShiftingLyapunov::Vertex => ", vertex Lyapunov S_i with a common slack G",
        }
    );
    let t1 = std::time::Instant::now();
    let mut info = sum_info(&parts.iter().map(|d| &d.solve).collect::<Vec<_>>());
    let mut certificate = match lyapunov {
        // Full size: (32a)/(34a) at every vertex gain and (32b); the pole
        // regions are the blocks' (their certificates) and the checks below.
        ShiftingLyapunov::Common => {
            let main_only = ControllerSpec {
                regions: vec![None; nk],
                ..spec.clone()
            };
            let report = verify_controller(plant, &main_only, &g.y, &g.k, g.gamma, tol)?;
            assembled_cert(&spec.name, &formulation, &report, &info)
        }
        ShiftingLyapunov::Vertex => {
            let s_full: Vec<DMatrix<f64>> = (0..nk)
                .map(|m| {
                    let ms: Vec<&DMatrix<f64>> = blocks
                        .iter()
                        .zip(&block_s)
                        .map(|(b, s)| &s[local(b, m)])
                        .collect();
                    gather(blocks, &ms, |d| d, states, states, (nx, nx))
                })
                .collect();
            vertex_cert(
                plant,
                &hull_spec,
                structure,
                &parts,
                &g.k,
                &s_full,
                g.gamma,
                &formulation,
            )
        }
    };
    info.verify_time += t1.elapsed().as_secs_f64();
    let certs: Vec<&Certificate> = parts.iter().map(|d| &d.certificate).collect();
    certificate
        .pole_checks
        .extend(block_margins(structure, &certs, &gammas, "γ_c"));
    // Each block's sub-loop at every full vertex, in its own region.
    let mut worst = f64::NEG_INFINITY;
    for ((a, b), kn) in plant.a.iter().zip(&plant.b).zip(&g.k) {
        for (m, km) in kn.iter().enumerate() {
            let acl = a - b * km;
            for (blk, regs) in blocks.iter().zip(&block_regions) {
                let d = regs[local(blk, m)].disc;
                let sub_loop = sub(&acl, &blk.states, &blk.states);
                for z in super::linalg::eigenvalues(&sub_loop) {
                    worst = super::linalg::nan_max(
                        worst,
                        super::linalg::disc_excess(z, d.sigma, d.rho),
                    );
                }
            }
        }
    }
    certificate.pole_checks.push(Margin {
        label: format!(
            "eig of every block's loop A_b − B_b K_b at each of the {nk} vertex gains in the \
             region of its own ψ (max |z − σ| − ρ)"
        ),
        value: worst,
        ok: worst < 0.0,
    });
    let mut d = assembled_design(&hull_spec, g, formulation, certificate, info);
    check_assembled(plant, &hull_spec, ts, &mut d, solve_time, &certs);
    Ok(d)
}

/// The full-size certificate of the vertex-Lyapunov shifting law: every
/// block's LMI margins (prefixed `block b:`), and, on the unmodified data,
/// [`vertex::vertex_checks`] of the assembled law (the `2^N` vertex gains
/// `k_all[0]`, the block-diagonal `S_m = diag_b S_{b, m_b}`, the hull discs
/// of `hull_spec`) at all `4^N` pairs up to [`FULL_PAIRS_MAX`]; beyond, the
/// largest entry of `A`, `B`, `Q_c`, `R_c` outside the blocks, which must be
/// exactly 0 for the blocks' certificates to cover the full loop.
#[allow(clippy::too_many_arguments)]
fn vertex_cert(
    plant: &PlantData,
    hull_spec: &ControllerSpec,
    structure: &BlockStructure,
    parts: &[ControllerDesign],
    k_all: &[Vec<DMatrix<f64>>],
    s_full: &[DMatrix<f64>],
    gamma: f64,
    formulation: &str,
) -> Certificate {
    let mut margins = vec![];
    let mut worst_lmi = f64::NEG_INFINITY;
    for (b, d) in parts.iter().enumerate() {
        worst_lmi = worst_lmi.max(d.certificate.worst_lmi);
        margins.extend(d.certificate.margins.iter().map(|m| Margin {
            label: format!("block {}: {}", b + 1, m.label),
            ..m.clone()
        }));
    }
    let mut pole_checks = vec![Margin {
        label: format!("measured: formulation {formulation}"),
        value: margins.len() as f64,
        ok: true,
    }];
    let nk = s_full.len();
    if plant.a.len() == 1 && nk * nk <= FULL_PAIRS_MAX {
        for m in vertex::vertex_checks(plant, hull_spec, &k_all[0], s_full, gamma) {
            pole_checks.push(Margin {
                label: format!("full size, assembled: {}", m.label),
                ..m
            });
        }
    } else {
        let off = off_block_max(plant, hull_spec, structure);
        pole_checks.push(Margin {
            label: "full size: largest entry of A_n, B_n, Q_c, R_c outside the blocks (must be 0)"
                .into(),
            value: off,
            ok: off == 0.0,
        });
    }
    let certified = parts.iter().all(|d| d.certificate.certified)
        && margins.iter().all(|m| m.ok)
        && pole_checks.iter().all(|m| m.ok);
    Certificate {
        problem: hull_spec.name.clone(),
        worst_lmi,
        worst_equality: 0.0,
        margins,
        pole_checks,
        certified,
    }
}

/// The largest `|entry|` of the plant's `A_n`, `B_n` and of `Q_c`, `R_c`
/// coupling two different blocks.
fn off_block_max(plant: &PlantData, spec: &ControllerSpec, structure: &BlockStructure) -> f64 {
    let (nx, nu, _, _) = structure.dims;
    let mut sb = vec![0; nx];
    let mut ub = vec![0; nu];
    for (b, blk) in structure.blocks.iter().enumerate() {
        blk.states.iter().for_each(|&i| sb[i] = b);
        blk.inputs.iter().for_each(|&i| ub[i] = b);
    }
    let worst = |m: &DMatrix<f64>, rb: &[usize], cb: &[usize]| {
        let mut w = 0.0f64;
        for j in 0..m.ncols() {
            for i in 0..m.nrows() {
                if rb[i] != cb[j] {
                    w = w.max(m[(i, j)].abs());
                }
            }
        }
        w
    };
    let mut w = worst(&spec.q_c, &sb, &sb).max(worst(&spec.r_c, &ub, &ub));
    for (a, b) in plant.a.iter().zip(&plant.b) {
        w = w.max(worst(a, &sb, &sb)).max(worst(b, &sb, &ub));
    }
    w
}
