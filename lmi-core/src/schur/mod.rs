//! A Schur-complement interior-point backend for the lowering's LMIs
//! ([`Backend::Schur`](crate::Backend::Schur)).
//!
//! The lowered problem `S(x) = g₀ + G x ∈ K` with only PSD cones is the
//! dual-form SDP `min cᵀx s.t. Z = F₀ + Σᵢ xᵢ Fᵢ ⪰ 0` with free x. Its
//! unknowns are few (tens to hundreds) and its blocks small and many, so
//! the classical primal–dual method (as in SDPA, CSDP, SDPT3) forms and
//! factors the dense n×n Schur complement instead of a KKT system of the
//! size of all svec rows. The modules:
//!
//! | module | concept |
//! | --- | --- |
//! | `data` | the block-sparse `F₀, Fᵢ` from the lowering, column and block scaling |
//! | `ipm` | the HKM primal–dual path-following iteration with Mehrotra's predictor–corrector |
//!
//! Equality rows (zero cones) are not supported: the dispatcher in
//! [`Problem::solve`](crate::Problem::solve) hands such problems to Clarabel.
//! A point is returned only when every block of `F(x)` (the lowering's
//! slack, margins included) is positive definite.

mod data;
mod ipm;

use crate::conic::Conic;
use crate::solve::SolverSettings;
use data::SdpData;
pub(crate) use data::Unsupported;
pub(crate) use ipm::{IpmResult, IpmStatus};

/// Solves the lowered problem; `Err` if it has a form this backend does not
/// handle. `progress` as in `ipm::run`; the result's point and objectives
/// are the lowering's (unscaled).
pub(crate) fn solve(
    conic: &Conic,
    settings: &SolverSettings,
    progress: &mut dyn FnMut(u32, f64, f64, f64, f64, f64, f64),
) -> Result<IpmResult, Unsupported> {
    let data = SdpData::from_conic(conic)?;
    let os = data.obj_scale;
    let mut r = ipm::run(&data, settings, &mut |it, p, d, g, rp, rd, s| {
        progress(it, p * os, d * os, g, rp, rd, s)
    });
    for (x, d) in r.x.iter_mut().zip(&data.col_scale) {
        *x *= d;
    }
    r.pobj *= os;
    r.dobj *= os;
    Ok(r)
}
