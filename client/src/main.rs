//! `pushoff`: the user CLI (skill queries and the offline study). One file per subcommand under
//! `cmd/`; `cmd/mod.rs` holds the clap definitions and what `analyze` and `fit` share.

mod cmd;

use clap::Parser;

fn main() -> std::process::ExitCode {
    pushoff_proto::cli::run_main(|| cmd::run(cmd::Cli::parse()))
}
