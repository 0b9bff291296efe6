//! `pushoff import-c3d`.

use pushoff_proto::outln;
use std::path::Path;

use std::collections::BTreeMap;
use std::path::PathBuf;

use pushoff_skill::{FileError, LabelMap, TrialSheet, import_c3d, write_recording};

/// True when `a` and `b` name the same file (both existing), or the same path.
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) => x == y,
        _ => a == b,
    }
}

/// Imports `file` with `map` into `out`.
pub fn run(file: &Path, map: &Path, out: &Path) -> anyhow::Result<()> {
    for (input, what) in [(file, "the C3D file"), (map, "the label map")] {
        refuse_overwrite(input, what, out)?;
    }
    let label_map = LabelMap::load(map)?;
    let line = import_one(file, &label_map, map, out)?;
    outln!("{line}");
    Ok(())
}

/// Fails when writing `out` would overwrite `input` (`what` names it).
fn refuse_overwrite(input: &Path, what: &str, out: &Path) -> anyhow::Result<()> {
    anyhow::ensure!(
        !same_file(input, out),
        "--out {} is {what}: importing would overwrite its own input; choose another output file",
        out.display()
    );
    Ok(())
}

/// Imports one file with a map (read from `map_path`) into `out`; the line saying what it
/// wrote.
fn import_one(file: &Path, label_map: &LabelMap, map_path: &Path, out: &Path) -> anyhow::Result<String> {
    let rec = import_c3d(file, label_map, map_path).map_err(|e| {
        if matches!(e, FileError::MissingLabels { .. }) {
            anyhow::anyhow!(
                "{e}\n`pushoff inspect-c3d {} --map {}` lists the file's labels beside the map's",
                file.display(),
                map_path.display()
            )
        } else {
            e.into()
        }
    })?;
    write_recording(out, &rec, None)?;
    let peak = rec
        .wall
        .iter()
        .map(|w| (w.force_n[0].powi(2) + w.force_n[1].powi(2) + w.force_n[2].powi(2)).sqrt())
        .fold(0.0, f64::max);
    Ok(format!(
        "import-c3d: {} -> {}: {} frames at {} Hz, {} joints, {} wall samples at {} Hz (peak |F| {:.1} N), subject {}, condition {}",
        file.display(),
        out.display(),
        rec.joints_m.len(),
        rec.mocap_rate_hz,
        rec.joint_names.len(),
        rec.wall.len(),
        rec.wall_rate_hz,
        peak,
        rec.subject.id,
        rec.condition
    ))
}

/// Imports every trial of the sheet `sheet` with `map` into the folder `out`, one
/// `FILE_STEM.mcap` per trial. A trial that fails is reported with its line and the others are
/// imported; the command fails if any did.
pub fn run_sheet(sheet: &Path, map: &Path, out: &Path) -> anyhow::Result<()> {
    let label_map = LabelMap::load(map)?;
    let trials = TrialSheet::load(sheet)?.trials;
    // One output per trial, named by its file's stem: two files of one stem would overwrite
    // each other, so that is refused before anything is written.
    let targets: Vec<PathBuf> = trials
        .iter()
        .map(|t| out.join(format!("{}.mcap", t.file.file_stem().map(|s| s.to_string_lossy()).unwrap_or_default())))
        .collect();
    let mut first_of: BTreeMap<&Path, usize> = BTreeMap::new();
    for (t, target) in trials.iter().zip(&targets) {
        if let Some(first) = first_of.insert(target, t.line) {
            anyhow::bail!(
                "{}: lines {first} and {} would both import into {} (their files share a stem)",
                sheet.display(),
                t.line,
                target.display()
            );
        }
        for (input, what) in
            [(t.file.as_path(), "a trial's C3D file"), (map, "the label map"), (sheet, "the trial sheet")]
        {
            refuse_overwrite(input, what, target)?;
        }
    }
    std::fs::create_dir_all(out).map_err(|e| anyhow::anyhow!("--out {}: {e}", out.display()))?;
    let mut failed = Vec::new();
    for (t, target) in trials.iter().zip(&targets) {
        match import_one(&t.file, &t.label_map(&label_map), map, target) {
            Ok(line) => outln!("{line}"),
            Err(e) => {
                eprintln!("error: {}:{}: {e:#}", sheet.display(), t.line);
                failed.push(t.line.to_string());
            }
        }
    }
    let done = trials.len() - failed.len();
    outln!(
        "import-c3d: {done} of {} of {} imported into {}",
        pushoff_proto::count(trials.len(), "trial"),
        sheet.display(),
        out.display()
    );
    anyhow::ensure!(
        failed.is_empty(),
        "{} of {} failed (lines {} of {}, above); the others are imported",
        failed.len(),
        pushoff_proto::count(trials.len(), "trial"),
        failed.join(", "),
        sheet.display()
    );
    Ok(())
}
