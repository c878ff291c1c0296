//! Writing formatted text into a `String` without a `Result` to handle.
//!
//! `fmt::Write` for `String` never fails (it only grows the buffer), so the
//! report and the subcommands' summaries append through [`w!`] and [`wln!`],
//! the infallible forms of `write!` and `writeln!`, instead of an
//! `.expect(…)` after every `write!`.

use std::fmt;

/// A `String` (or a `&mut String`) that formatted text is appended to.
pub(crate) trait Out {
    /// Appends `args`, as `write!` would.
    fn put(&mut self, args: fmt::Arguments<'_>);
}

impl Out for String {
    fn put(&mut self, args: fmt::Arguments<'_>) {
        fmt::Write::write_fmt(self, args).expect("fmt::Write for String never fails");
    }
}

/// `write!` into a `String` that cannot fail: `w!(s, "{x}")` appends to `s`
/// (a `String` or a `&mut String`).
macro_rules! w {
    ($s:expr, $($arg:tt)*) => {{
        use $crate::out::Out as _;
        ($s).put(format_args!($($arg)*))
    }};
}

/// `writeln!` into a `String` that cannot fail: `wln!(s, "{x}")` appends the
/// text and a newline, `wln!(s)` a newline alone.
macro_rules! wln {
    ($s:expr) => {{
        use $crate::out::Out as _;
        ($s).put(format_args!("\n"))
    }};
    ($s:expr, $($arg:tt)*) => {{
        use $crate::out::Out as _;
        ($s).put(format_args!("{}\n", format_args!($($arg)*)))
    }};
}
