//! Helpers shared by the root integration tests.

pub mod arms;
pub mod hold;
pub mod replay;
