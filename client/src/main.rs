//! `pushoff`: the user CLI. One file per subcommand under `cmd/`.

mod cmd;

use clap::Parser;

fn main() -> std::process::ExitCode {
    pushoff_proto::cli::run_main(|| cmd::run(cmd::Cli::parse()))
}
