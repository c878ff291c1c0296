//! `lpvkit` library: the command-line tool's subcommands as functions
//! ([`cmd`]: each has an `Args` struct and a `run`, which the `lpvkit`
//! binary and the Python module call alike), its error type ([`error`]) and
//! the report of `lpvkit reproduce` (figures, tables, the case study).

// The subcommands name the report as `lpvkit::report`, as the binary did.
extern crate self as lpvkit;

// `w!` and `wln!`, the infallible `write!`/`writeln!` into a `String`:
// declared first so that every module below can use them.
#[macro_use]
mod out;

pub mod cmd;
pub mod digest;
pub mod error;
pub mod report;

/// The README's Rust snippets, compiled and run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
