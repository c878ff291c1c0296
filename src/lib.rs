//! `lpvkit` library: the parts of the command-line tool that are worth
//! testing on their own (the report of `lpvkit reproduce`: figures, tables,
//! the case study).

pub mod report;

/// The README's Rust snippets, compiled and run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
