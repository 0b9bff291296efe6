//! What every pushoff binary's `main` shares (feature `cli`): [`run_main`] and the
//! [`outln!`](crate::outln) macro.

use std::process::ExitCode;

/// Sets up logging (the `RUST_LOG` filter, default `warn` with Zenoh's own messages from `error`
/// up: the binaries report what Zenoh refused themselves; to stderr), runs `run`, and turns an
/// error into `error: ...` (with its causes) on stderr and exit code 1.
pub fn run_main(run: impl FnOnce() -> anyhow::Result<()>) -> ExitCode {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn,zenoh=error,zenoh_transport=error"));
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).init();
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(1)
        }
    }
}

/// `println!` that ignores a closed stdout (e.g. piped into `head`) instead of panicking.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}
