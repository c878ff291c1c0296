//! One module per subcommand; each exposes an `Args` struct (clap) and `run`.
pub mod dynamics;
pub mod lmi_demo;
pub mod model;
pub mod reproduce;
pub mod simulate;
