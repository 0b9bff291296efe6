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

/// A flag set on Ctrl-C (SIGINT) or SIGTERM, for binaries that finish their work in hand before
/// they stop (they say so on standard error). A second signal exits at once (code 130).
pub fn stop_on_signals() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    stop_on_signals_saying(Some("stopping: finishing the work in hand (a second Ctrl-C stops at once)"))
}

/// [`stop_on_signals`] printing `message` (if any) on standard error at the first signal: none
/// for a binary with no work in hand to finish (`pushoff watch`).
pub fn stop_on_signals_saying(message: Option<&'static str>) -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let flag = std::sync::Arc::new(AtomicBool::new(false));
    let set = flag.clone();
    let spawned = std::thread::Builder::new().name("signals".into()).spawn(move || {
        let runtime = match tokio::runtime::Builder::new_current_thread().enable_all().build() {
            Ok(r) => r,
            Err(e) => {
                tracing::warn!("no signal handling: {e}");
                return;
            }
        };
        runtime.block_on(async move {
            let Ok(mut term) = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) else {
                tracing::warn!("no SIGTERM handling");
                return;
            };
            loop {
                tokio::select! {
                    _ = tokio::signal::ctrl_c() => {}
                    _ = term.recv() => {}
                }
                if set.swap(true, Ordering::SeqCst) {
                    std::process::exit(130);
                }
                if let Some(message) = message {
                    eprintln!("{message}");
                }
            }
        });
    });
    if let Err(e) = spawned {
        tracing::warn!("no signal handling: {e}");
    }
    flag
}
