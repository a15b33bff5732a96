//! What every faultmon binary's `main` does the same way: parse the arguments (a parse failure is
//! a usage error, 64) and turn a subcommand's result into one line on stderr and its exit code.

use crate::exit::Exit;
use clap::Parser;
use std::process::ExitCode;

/// Parses the command line of `name` into `T`, or ends the process: `--help` and `--version`
/// exit 0, every other parse failure exits 64 like a bad config (clap's own 2 is a code systemd
/// would restart on).
pub fn parse_or_exit<T: Parser>() -> Result<T, ExitCode> {
    crate::signals::die_with_parent_if_asked();
    T::try_parse().map_err(|e| {
        let _ = e.print();
        if e.use_stderr() {
            Exit::Usage.into()
        } else {
            Exit::Success.into()
        }
    })
}

/// The exit code of a subcommand's result, with its failure as one line on stderr.
pub fn report<E: std::fmt::Display>(name: &str, r: Result<Exit, E>) -> ExitCode
where
    for<'a> &'a E: Into<Exit>,
{
    match r {
        Ok(code) => code.into(),
        Err(e) => {
            eprintln!("{name}: {e}");
            let code: Exit = (&e).into();
            code.into()
        }
    }
}
