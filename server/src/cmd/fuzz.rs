//! `fuzz`: hostile input against every decoder, for a given time per target; prints a table.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Context as _;
use pushoff_proto::outln;
use pushoff_server::fuzz;

/// What `fuzz` was asked to do.
#[derive(Debug, clap::Args)]
pub(crate) struct FuzzArgs {
    /// Seconds per target.
    #[arg(long, default_value_t = 60.0)]
    pub(crate) seconds: f64,
    /// Targets, comma-separated (default: all of keys, messages, robot, mcap, c3d).
    #[arg(long, value_delimiter = ',')]
    pub(crate) targets: Vec<String>,
    /// Seed of the mutations.
    #[arg(long, default_value_t = 1)]
    pub(crate) seed: u64,
    /// A folder of extra seeds by extension (.json, .c3d, .mcap, .toml, .urdf, .key), such
    /// as a lab's own C3D files.
    #[arg(long)]
    pub(crate) corpus: Option<PathBuf>,
    /// Where inputs that panicked or were slow are saved.
    #[arg(long, default_value = "fuzz-findings")]
    pub(crate) out: PathBuf,
    /// An input taking longer than this is saved as slow, ms.
    #[arg(long, default_value_t = 1000.0)]
    pub(crate) slow_ms: f64,
}

pub(crate) fn fuzz_command(args: &FuzzArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= 86_400.0,
        "--seconds {}: expected more than 0, at most a day",
        args.seconds
    );
    anyhow::ensure!(
        args.slow_ms.is_finite() && args.slow_ms > 0.0,
        "--slow-ms {}: expected a positive time",
        args.slow_ms
    );
    for t in &args.targets {
        anyhow::ensure!(
            fuzz::TARGETS.contains(&t.as_str()),
            "--targets: no target {t} (targets: {})",
            fuzz::TARGETS.join(", ")
        );
    }
    let scratch = args.out.join(".scratch");
    let all = fuzz::targets(args.corpus.as_deref(), &scratch).with_context(|| {
        format!("the corpus {}", args.corpus.as_deref().map_or("(none)".into(), |p| p.display().to_string()))
    })?;
    let chosen: Vec<_> =
        all.iter().filter(|t| args.targets.is_empty() || args.targets.iter().any(|n| n == t.name)).collect();
    outln!(
        "fuzz: {} targets, {} s each, seed {}, inputs that panic or take over {} ms saved in {}",
        chosen.len(),
        args.seconds,
        args.seed,
        args.slow_ms,
        args.out.display()
    );
    let mut rows = Vec::new();
    for t in chosen {
        let row = fuzz::fuzz(
            t,
            Duration::from_secs_f64(args.seconds),
            args.seed,
            Duration::from_secs_f64(args.slow_ms / 1e3),
            &args.out,
        )
        .with_context(|| format!("{}", args.out.display()))?;
        outln!("fuzz: {} done: {} inputs, {} panics, {} slow", row.target, row.executions, row.panics, row.slow);
        if let Some(p) = &row.first_panic {
            outln!("fuzz: {}: the first panic said: {p}", row.target);
        }
        rows.push((row, t.seeds.len()));
    }
    let _ = std::fs::remove_dir_all(&scratch);
    outln!();
    outln!("| target | seeds | inputs | inputs/s | panics | slow (> {} ms) | slowest, ms |", args.slow_ms);
    outln!("|---|---|---|---|---|---|---|");
    for (r, seeds) in &rows {
        outln!(
            "| {} | {seeds} | {} | {:.0} | {} | {} | {:.2} |",
            r.target,
            r.executions,
            r.per_s,
            r.panics,
            r.slow,
            r.slowest_ms
        );
    }
    let bad: Vec<&PathBuf> = rows.iter().flat_map(|(r, _)| &r.saved).collect();
    if bad.is_empty() {
        outln!("fuzz: no input panicked or was slow");
        Ok(())
    } else {
        for p in &bad {
            outln!("  {}", p.display());
        }
        anyhow::bail!(
            "{} inputs panicked or were slow (saved above; copy them to server/tests/fuzz-regressions/ as regression tests)",
            bad.len()
        )
    }
}
