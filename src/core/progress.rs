//! Progress bars on stderr, drawn only when stderr is a terminal
//! (interfaces.md: quiet in pipes, nothing on stdout).
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;

/// A bar of `len` steps labelled `msg`; hidden unless stderr is a TTY.
pub fn bar(len: u64, msg: &str) -> ProgressBar {
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    if !std::io::stderr().is_terminal() {
        pb.set_draw_target(ProgressDrawTarget::hidden());
    }
    if let Ok(style) = ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}") {
        pb.set_style(style.progress_chars("=> "));
    }
    pb.set_message(msg.to_string());
    pb
}

/// One log line on stderr when it is a terminal (quiet in pipes).
pub fn note(msg: &str) {
    if std::io::stderr().is_terminal() {
        eprintln!("{msg}");
    }
}
