//! One module per subcommand; each exposes an `Args` struct (clap) and `run`.
pub mod dynamics;
pub mod init;
pub mod inspect;
pub mod lmi_demo;
pub mod model;
pub mod reproduce;
pub mod simulate;
pub mod synth;

/// Writes `text` and a newline to stdout. A closed pipe (`lpvkit … | head`)
/// is not an error; any other write error (e.g. a full disk) is exit code 1,
/// never a panic.
pub fn print_stdout(text: &str) -> Result<(), crate::error::CliError> {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(crate::error::CliError::other(
            format!("cannot write to stdout: {e}"),
        )),
        _ => Ok(()),
    }
}
