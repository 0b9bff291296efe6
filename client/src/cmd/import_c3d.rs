//! `pushoff import-c3d`.

use pushoff_proto::outln;
use std::path::Path;

use pushoff_skill::{FileError, LabelMap, import_c3d, write_recording};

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
        anyhow::ensure!(
            !same_file(input, out),
            "--out {} is {what}: importing would overwrite its own input; choose another output file",
            out.display()
        );
    }
    let label_map = LabelMap::load(map)?;
    let rec = import_c3d(file, &label_map, map).map_err(|e| {
        if matches!(&e, FileError::C3dContent { what, .. } if what.starts_with("POINT:LABELS has no")) {
            anyhow::anyhow!(
                "{e}\n`pushoff inspect-c3d {} --map {}` lists the file's labels beside the map's",
                file.display(),
                map.display()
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
    outln!(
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
    );
    Ok(())
}
