//! Subcommands of `pushoff`.

mod analyze;
mod fit;
mod import_c3d;
mod inspect_c3d;
mod query;
mod study;
mod synth;
mod watch;

use std::path::PathBuf;

use clap::{Parser, Subcommand};

/// pushoff: human wall push-offs turned into robot skills.
#[derive(Debug, Parser)]
#[command(name = "pushoff", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Ask a pushoff server for a skill; prints the answer as JSON.
    Query {
        #[command(flatten)]
        net: pushoff_proto::net::CommonArgs,
        #[command(flatten)]
        at: Asked,
        /// How long to wait for the answer, ms.
        #[arg(long, default_value_t = 2000)]
        timeout_ms: u64,
    },
    /// Ask a pushoff server for the pushing trajectory a robot executes (the reflex
    /// controller's hand targets from first contact through the push and the recovery); prints
    /// it as JSON, or CSV with `--csv`.
    Trajectory {
        #[command(flatten)]
        net: pushoff_proto::net::CommonArgs,
        #[command(flatten)]
        at: Asked,
        /// Samples per second (1-2000).
        #[arg(long, default_value_t = pushoff_proto::TRAJECTORY_RATE_DEFAULT_HZ)]
        rate_hz: f64,
        /// Frame of the positions: shoulder or body.
        #[arg(long, default_value = "shoulder")]
        frame: String,
        /// Print CSV (a header, then a line per point) instead of JSON.
        #[arg(long)]
        csv: bool,
        /// How long to wait for the answer, ms.
        #[arg(long, default_value_t = 2000)]
        timeout_ms: u64,
    },
    /// Print every skill improvement and campaign status a server publishes, and what its status
    /// shows changing (the server up, gone and back, agents joining and leaving, every campaign
    /// done), a line each, until Ctrl-C; waits for a server that is not up yet.
    Watch {
        #[command(flatten)]
        net: pushoff_proto::net::CommonArgs,
        /// Stop after this many seconds.
        #[arg(long)]
        for_s: Option<f64>,
    },
    /// A running server's campaigns, agents alive and trial counters.
    Status {
        #[command(flatten)]
        net: pushoff_proto::net::CommonArgs,
        /// Print one JSON object instead of a table.
        #[arg(long)]
        json: bool,
        /// How long to wait for the answers, ms.
        #[arg(long, default_value_t = 2000)]
        timeout_ms: u64,
    },
    /// Make the synthetic study: 11 subjects x 18 conditions x 3 repetitions, one MCAP each.
    Synth {
        /// Output folder (created).
        #[arg(long)]
        out: PathBuf,
        /// Seed of everything random.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Analyse recordings: OUT/table1.csv, OUT/table1.md, OUT/pushes.csv, OUT/plots/*.svg.
    Analyze {
        /// Folder of *.mcap recordings.
        dir: PathBuf,
        /// Output folder (created).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        opts: AnalysisOpts,
    },
    /// Fit the skill library of the recordings in DIR.
    Fit {
        /// Folder of *.mcap recordings.
        dir: PathBuf,
        /// Output skill library (JSON).
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        opts: AnalysisOpts,
    },
    /// Import a C3D file with a label map into a pushoff MCAP recording, or every trial of a
    /// trial sheet (`--trials`) into a folder of them.
    ImportC3d {
        /// The C3D file (not with `--trials`).
        #[arg(required_unless_present = "trials", conflicts_with = "trials")]
        file: Option<PathBuf>,
        /// Label map (TOML).
        #[arg(long)]
        map: PathBuf,
        /// Output MCAP file; with `--trials` a folder, one FILE_STEM.mcap per trial.
        #[arg(long)]
        out: PathBuf,
        /// A trial sheet (CSV: file, subject, mass_kg, height_m, sex, condition, repetition),
        /// each row a C3D file (relative to the sheet) and its subject and condition, which
        /// replace the map's `[subject]` and `[condition]`.
        #[arg(long)]
        trials: Option<PathBuf>,
    },
    /// What a C3D file holds (frames, rates, point and analog labels, force platforms); with
    /// `--map`, which labels of a label map the file lacks; with `--draft-map`, a first label map
    /// for the file on standard output.
    InspectC3d {
        /// The C3D file.
        file: PathBuf,
        /// A label map (TOML) to check against the file: every joint's labels, found or missing,
        /// and the wall sensor; fails when the map does not fit.
        #[arg(long, conflicts_with = "draft_map")]
        map: Option<PathBuf>,
        /// Print a draft label map for the file (joints mapped from Plug-in Gait and pyCGM2
        /// names it holds; wall, subject and condition to edit), e.g. `> lab.toml`.
        #[arg(long)]
        draft_map: bool,
        /// Print one JSON object instead: `file`, `info` (frames, rates, labels, platforms) and,
        /// with `--map`, `map`, `fit` (each joint's labels and those missing, wall problems) and
        /// `fits`.
        #[arg(long, conflicts_with = "draft_map")]
        json: bool,
    },
    /// The whole offline study in one go: synth, analyze and fit into OUT.
    Study {
        /// Output folder: OUT/recordings, OUT/analysis, OUT/skills.json.
        #[arg(long)]
        out: PathBuf,
        /// Seed of everything random.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

/// What `query` and `trajectory` ask for: a robot, a speed and two angles.
#[derive(Debug, Clone, clap::Args)]
pub struct Asked {
    /// Robot (`human` for the unretargeted model; it has no trajectory).
    #[arg(long)]
    robot: String,
    /// walking, jogging, or an approach speed in m/s (0.5-3; blended between the two).
    #[arg(long, allow_hyphen_values = true)]
    speed: String,
    /// Entry angle, degrees (0-90, any value: off-grid angles are interpolated).
    #[arg(long)]
    entry: f64,
    /// Exit angle, degrees (0-90).
    #[arg(long)]
    exit: f64,
}

impl Asked {
    fn speed(&self) -> anyhow::Result<pushoff_proto::SpeedQuery> {
        self.speed.parse().map_err(|e| anyhow::anyhow!("--speed: {e}"))
    }
}

/// Analysis options shared by `analyze` and `fit`.
#[derive(Debug, Clone, clap::Args)]
pub struct AnalysisOpts {
    /// Position low-pass cut-off, Hz.
    #[arg(long, default_value_t = 6.0)]
    cutoff_hz: f64,
    /// Place bone CoMs at de Leva's positions instead of the cylinder centres.
    #[arg(long)]
    de_leva_com: bool,
    /// Contact on-threshold, N.
    #[arg(long, default_value_t = 10.0)]
    threshold_n: f64,
    /// Fail on the first bad recording instead of skipping it.
    #[arg(long)]
    strict: bool,
}

impl AnalysisOpts {
    /// The defaults of the command line.
    pub fn standard() -> AnalysisOpts {
        AnalysisOpts { cutoff_hz: 6.0, de_leva_com: false, threshold_n: 10.0, strict: true }
    }

    fn settings(&self) -> anyhow::Result<pushoff_skill::AnalysisSettings> {
        let settings = pushoff_skill::AnalysisSettings {
            com_mode: if self.de_leva_com {
                pushoff_skill::ComMode::DeLeva
            } else {
                pushoff_skill::ComMode::CylinderCentre
            },
            cutoff_hz: self.cutoff_hz,
            on_threshold_n: self.threshold_n,
            off_threshold_n: self.threshold_n / 2.0,
            floor_n: (self.threshold_n / 5.0).min(2.0),
            ..Default::default()
        };
        settings.validate().map_err(|e| {
            let flag = match e.field {
                "cutoff_hz" => "--cutoff-hz",
                "on_threshold_n" | "off_threshold_n" | "floor_n" => "--threshold-n",
                other => other,
            };
            anyhow::anyhow!("{flag}: {e}")
        })?;
        Ok(settings)
    }
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Query { net, at, timeout_ms } => {
            query::run(&net, &at.robot, at.speed()?, (at.entry, at.exit), timeout_ms)
        }
        Command::Trajectory { net, at, rate_hz, frame, csv, timeout_ms } => {
            let params = pushoff_proto::TrajectoryParams::parse(&format!("rate_hz={rate_hz};frame={frame}"))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            query::trajectory(&net, &at.robot, at.speed()?, (at.entry, at.exit), &params, csv, timeout_ms)
        }
        Command::Watch { net, for_s } => watch::watch(&net, for_s),
        Command::Status { net, json, timeout_ms } => {
            watch::status(&net, json, std::time::Duration::from_millis(timeout_ms))
        }
        Command::Synth { out, seed } => synth::run(&out, seed).map(|_| ()),
        Command::Analyze { dir, out, opts } => analyze::run(&dir, &out, &opts).map(|_| ()),
        Command::Fit { dir, out, opts } => fit::run(&dir, &out, &opts),
        Command::ImportC3d { file, map, out, trials } => match (file, trials) {
            (_, Some(sheet)) => import_c3d::run_sheet(&sheet, &map, &out),
            (Some(file), None) => import_c3d::run(&file, &map, &out),
            (None, None) => anyhow::bail!("import-c3d needs a C3D file or --trials SHEET"),
        },
        Command::InspectC3d { file, map, draft_map, json } => {
            inspect_c3d::run(&file, map.as_deref(), inspect_c3d::Show { draft: draft_map, json })
        }
        Command::Study { out, seed } => study::run(&out, seed),
    }
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
pub fn progress(len: usize, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len as u64);
    if let Ok(style) = indicatif::ProgressStyle::with_template("{prefix:>8} [{bar:40}] {pos}/{len} {elapsed}") {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_prefix(what.to_owned());
    bar
}

/// Reads and analyses every recording of `dir` in parallel (a progress bar on stderr). Bad
/// recordings and copies are reported and skipped (or fail the command with `--strict`); at
/// least one must succeed.
pub fn load_and_analyze(
    dir: &std::path::Path,
    opts: &AnalysisOpts,
) -> anyhow::Result<(Vec<pushoff_skill::PushAnalysis>, pushoff_skill::AnalysisSettings)> {
    let settings = opts.settings()?;
    let files = pushoff_skill::recording_files(dir)?.len();
    let bar = progress(files, "analyze");
    let result = pushoff_skill::study::analyze_folder(dir, &settings, opts.strict, &|| bar.inc(1));
    bar.finish_and_clear();
    let (analyses, skipped) = result?;
    for e in &skipped {
        eprintln!("skipped: {e}");
    }
    if !skipped.is_empty() {
        eprintln!("warning: {} of {files} recordings skipped (see above; --strict makes this an error)", skipped.len());
    }
    Ok((analyses, settings))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verify_cli() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
