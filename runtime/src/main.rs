//! The `ppsl` command: a thin entry point over [`ppsl_runtime::cli`].

fn main() -> std::process::ExitCode {
    ppsl_runtime::cli::main()
}
