//! The `calib` command line: parse, call, print, exit code. No physics here.
mod cli;

fn main() {
    std::process::exit(cli::main_entry());
}
