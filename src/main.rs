//! The `kanegen` binary: the command line of `kanegen_cli` over the models compiled into
//! this package.
use std::process::ExitCode;

fn main() -> ExitCode {
    kanegen_cli::run(kanegen::all(), std::env::args_os())
}
