//! `lpv-control`: synthesis of the optimal RUIO and the shifting
//! state-feedback controller, runtime control laws, baselines and the
//! closed-loop simulator.

pub mod gains;
