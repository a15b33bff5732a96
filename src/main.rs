//! `faultmon`: thin command-line front of the library.
#![forbid(unsafe_code)]

use std::process::ExitCode;

fn main() -> ExitCode {
    faultmon::cli::main()
}
