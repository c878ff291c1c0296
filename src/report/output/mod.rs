//! From a [`CaseStudy`](super::case::CaseStudy) to the report: the paper's tables with our values
//! beside its own ([`tables`]), the four claims of the issue checked on our
//! runs ([`claims`]), the figures ([`figures`]), and the files
//! `report.md`, `tables.json`, `figN.svg`, `figN.png` ([`write_report`]).
//!
//! Units as the paper prints them: RMSE in degrees (Tables 8, 10), q̇₁ in
//! deg/s and τ_F in N·m (Table 9), saturation time in s.

mod claims;
mod files;
mod metrics;
mod plots;
mod tables;

pub use claims::{claims, claims_in, Claim};
pub use files::{json, markdown, readme_section, write_report, Written, DOCS_FIGURES};
pub use metrics::{
    mass_offset_deg, mass_offset_deg_in, mean_error_deg, torque_ringing, MASS_WINDOW,
};
pub use plots::{figures, poles, Points};
pub use tables::{extra_tables, tables, world_tables};

#[cfg(test)]
mod tests;
