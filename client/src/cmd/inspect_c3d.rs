//! `pushoff inspect-c3d`: what a C3D file holds, whether a label map fits it, a draft map for it.

use std::path::Path;

use pushoff_proto::outln;
use pushoff_skill::{C3dInfo, LabelMap, MapFit, draft_label_map, fit_label_map, inspect_c3d};

/// Longest line of a label list before it wraps.
const WIDTH: usize = 100;

/// `items` comma-separated, wrapped at [`WIDTH`], each line after the first indented by `indent`.
fn wrapped(items: &[String], indent: &str) -> String {
    let mut out = String::new();
    let mut len = 0;
    for (k, item) in items.iter().enumerate() {
        let piece = if k + 1 < items.len() { format!("{item},") } else { item.clone() };
        if len > 0 && len + 1 + piece.len() > WIDTH {
            out.push('\n');
            out.push_str(indent);
            len = indent.len();
        } else if len > 0 {
            out.push(' ');
            len += 1;
        }
        len += piece.len();
        out.push_str(&piece);
    }
    out
}

/// The labels, quoted, or `(none)`.
fn label_list(labels: &[String], indent: &str) -> String {
    if labels.is_empty() {
        return "(none)".into();
    }
    wrapped(&labels.iter().map(|l| format!("{l:?}")).collect::<Vec<_>>(), indent)
}

fn describe(file: &Path, info: &C3dInfo) {
    outln!("{}: {}", file.display(), info.summary());
    outln!("points: {}", label_list(&info.point_labels, "        "));
    outln!("analog: {}", label_list(&info.analog_labels, "        "));
    for p in &info.platforms {
        outln!(
            "platform {}: TYPE-{}, analog channels {:?}, peak |Fz| {:.1} N{}",
            p.index,
            p.plate_type,
            p.channels,
            p.peak_fz_n,
            if p.calibrated { " (calibrated with its CAL_MATRIX)" } else { "" }
        );
    }
}

/// Prints the map's fit joint by joint; returns how many labels are missing and how many joints
/// are unmapped.
fn report_fit(map: &Path, fit: &MapFit) -> (usize, usize) {
    outln!("map {}:", map.display());
    let (mut missing, mut unmapped) = (0, 0);
    for j in &fit.joints {
        match &j.labels {
            None => {
                unmapped += 1;
                outln!("  {}: not mapped", j.joint);
            }
            Some(labels) if labels.is_empty() => {
                unmapped += 1;
                outln!("  {}: no labels", j.joint);
            }
            Some(labels) if j.missing.is_empty() => outln!("  {} = {}: found", j.joint, label_list(labels, "    ")),
            Some(labels) => {
                missing += j.missing.len();
                outln!(
                    "  {} = {}: the file lacks {}",
                    j.joint,
                    label_list(labels, "    "),
                    label_list(&j.missing, "    ")
                );
            }
        }
    }
    if fit.wall.is_empty() {
        outln!("  wall: the file has the sensor the map names");
    }
    for w in &fit.wall {
        outln!("  wall: {w}");
    }
    (missing, unmapped)
}

/// What `inspect-c3d` prints besides the description: a draft map, or JSON.
#[derive(Debug, Clone, Copy)]
pub struct Show {
    /// `--draft-map`.
    pub draft: bool,
    /// `--json`.
    pub json: bool,
}

/// `pushoff inspect-c3d FILE [--map MAP | --draft-map] [--json]`.
pub fn run(file: &Path, map: Option<&Path>, show: Show) -> anyhow::Result<()> {
    let info = inspect_c3d(file)?;
    if show.draft {
        let name = file.file_name().map_or_else(|| file.display().to_string(), |n| n.to_string_lossy().into_owned());
        outln!("{}", draft_label_map(&info, &name).trim_end_matches('\n'));
        return Ok(());
    }
    let fit = map.map(|m| LabelMap::load(m).map(|l| (m, fit_label_map(&info, &l)))).transpose()?;
    if show.json {
        let value = serde_json::json!({
            "file": file.display().to_string(),
            "info": info,
            "map": map.map(|m| m.display().to_string()),
            "fits": fit.as_ref().map(|(_, f)| f.fits()),
            "fit": fit.as_ref().map(|(_, f)| f),
        });
        outln!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        describe(file, &info);
    }
    let Some((map, fit)) = fit else { return Ok(()) };
    if show.json {
        anyhow::ensure!(fit.fits(), "{} does not fit {} (the JSON's fit says where)", map.display(), file.display());
        return Ok(());
    }
    let (missing, unmapped) = report_fit(map, &fit);
    if fit.fits() {
        outln!(
            "the map fits the file's labels and wall sensor: pushoff import-c3d {} --map {} --out OUT.mcap",
            file.display(),
            map.display()
        );
        return Ok(());
    }
    anyhow::bail!(
        "{} does not fit {}: {missing} labels missing, {unmapped} joints unmapped, {} wall problems (above)",
        map.display(),
        file.display(),
        fit.wall.len()
    )
}
