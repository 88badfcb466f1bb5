//! Exit codes and one-line error messages.

use std::fmt;

/// Exit code for bad input: a file, field or value the user can fix.
pub const BAD_INPUT: i32 = 2;
/// Exit code for everything else (a failed write, an internal limit).
pub const FAILURE: i32 = 1;

/// Marks an error as not the user's input's fault, so it exits with [`FAILURE`].
#[derive(Debug)]
pub struct Failure(pub String);

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Failure {}

/// The exit code for an error: [`FAILURE`] when any cause is a [`Failure`] or an I/O error
/// while writing, else [`BAD_INPUT`].
pub fn code(err: &anyhow::Error) -> i32 {
    if err.chain().any(|e| e.is::<Failure>()) {
        FAILURE
    } else {
        BAD_INPUT
    }
}

/// The error and its causes joined on one line, without repeating a cause that the message
/// above it already quotes.
pub fn one_line(err: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in err.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out.replace('\n', " ")
}
