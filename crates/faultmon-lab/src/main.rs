//! `faultmon-lab`: thin command-line front of the lab library.
#![forbid(unsafe_code)]

use std::process::ExitCode;

fn main() -> ExitCode {
    faultmon_lab::cli::main()
}
