//! The bounded eigenvalue routine of the workspace, [`lpv_linalg::eig`]
//! (every spectral radius of this crate: the synthesis checks, the delay
//! sweep, the PD baseline's sampled loop, the reference gains).

pub use lpv_linalg::eig::{eigenvalues, nan_max, spectral_radius};
