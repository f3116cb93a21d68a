//! The `ppsl` command: a client of the runtime's embedding API ([`ppsl_runtime::api`]). The
//! command line itself (clap arguments, the reporter, exit codes, output paths) is
//! [`cli`], part of the binary and not of the library's public API.

mod cli;

fn main() -> std::process::ExitCode {
    cli::main()
}
