//! A lab's trial sheet: which C3D file is which push by whom, so that one label map serves a
//! whole session (`pushoff import-c3d --map lab.toml --trials trials.csv --out recordings`).
//!
//! The sheet is CSV with a header row naming at least these columns, in any order:
//!
//! ```text
//! file,subject,mass_kg,height_m,sex,condition,repetition
//! trial01.c3d,P01,72.5,1.78,male,walking-0-45,1
//! trial02.c3d,P01,72.5,1.78,male,walking-0-45,2
//! ```
//!
//! `file` is relative to the sheet's folder (or absolute); `sex` is `female` or `male`;
//! `condition` is `SPEED-ENTRY-EXIT` (degrees); `repetition` a whole number from 1. Other columns
//! (notes, dates) are ignored. Fields are separated by commas and trimmed; a field may be wrapped
//! in double quotes, but may not itself hold a comma. Blank lines and lines starting with `#`
//! are skipped; a byte-order mark before the header and Windows line ends are read as a
//! spreadsheet writes them. Each row's subject and condition replace the label map's `[subject]` and
//! `[condition]` (which the map may then leave out).

use std::path::{Path, PathBuf};

use crate::c3d::{ConditionMap, LabelMap, SubjectMap};
use crate::error::FileError;

/// The columns a trial sheet must have.
pub const TRIAL_SHEET_COLUMNS: [&str; 7] = ["file", "subject", "mass_kg", "height_m", "sex", "condition", "repetition"];

/// One row of a trial sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// Line of the sheet (1-based), for messages.
    pub line: usize,
    /// The C3D file, resolved against the sheet's folder.
    pub file: PathBuf,
    /// Who pushed.
    pub subject: SubjectMap,
    /// Which push.
    pub condition: ConditionMap,
}

impl Trial {
    /// `map` with this trial's subject and condition in place of its own.
    pub fn label_map(&self, map: &LabelMap) -> LabelMap {
        LabelMap { subject: Some(self.subject.clone()), condition: Some(self.condition.clone()), ..map.clone() }
    }
}

/// A trial sheet, read.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSheet {
    /// The rows, in the sheet's order.
    pub trials: Vec<Trial>,
}

/// A field without its surrounding whitespace and double quotes.
fn field(s: &str) -> &str {
    let s = s.trim();
    s.strip_prefix('"').and_then(|t| t.strip_suffix('"')).unwrap_or(s)
}

impl TrialSheet {
    /// Reads a sheet from a CSV file; files are resolved against its folder.
    pub fn load(path: &Path) -> Result<Self, FileError> {
        let text = std::fs::read_to_string(path).map_err(|e| FileError::io(path, e))?;
        Self::parse(path, &text)
    }

    /// Parses a sheet; `path` names it in errors and its folder resolves relative files.
    pub fn parse(path: &Path, text: &str) -> Result<Self, FileError> {
        let err = |line: usize, why: String| FileError::TrialSheet { path: path.to_owned(), line, why };
        let base = path.parent().unwrap_or_else(|| Path::new(""));
        // A spreadsheet's UTF-8 export may begin with a byte-order mark.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut rows = text
            .lines()
            .enumerate()
            .map(|(k, l)| (k + 1, l))
            .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
        let (header_line, header) = rows.next().ok_or_else(|| err(1, "no header row (and no trials)".into()))?;
        if !header.contains(',') && header.contains(';') {
            return Err(err(header_line, "fields are separated by ';': save the sheet as comma-separated CSV".into()));
        }
        let names: Vec<&str> = header.split(',').map(field).collect();
        let column = |name: &str| {
            names.iter().position(|n| n.eq_ignore_ascii_case(name)).ok_or_else(|| {
                err(header_line, format!("no column {name:?} (a trial sheet needs {})", TRIAL_SHEET_COLUMNS.join(", ")))
            })
        };
        let [file, subject, mass, height, sex, condition, repetition] = TRIAL_SHEET_COLUMNS.map(column);
        let (file, subject, mass, height) = (file?, subject?, mass?, height?);
        let (sex, condition, repetition) = (sex?, condition?, repetition?);
        let mut trials = Vec::new();
        for (line, text) in rows {
            let cells: Vec<&str> = text.split(',').map(field).collect();
            let cell = |k: usize, name: &str| -> Result<&str, FileError> {
                match cells.get(k) {
                    Some(v) if !v.is_empty() => Ok(v),
                    _ => Err(err(line, format!("{name} is empty"))),
                }
            };
            let number = |k: usize, name: &str| -> Result<f64, FileError> {
                let v = cell(k, name)?;
                v.parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| err(line, format!("{name} = {v:?} is not a positive number")))
            };
            let rep = cell(repetition, "repetition")?;
            let rep: u32 = rep
                .parse()
                .ok()
                .filter(|r| *r >= 1)
                .ok_or_else(|| err(line, format!("repetition = {rep:?} is not a whole number from 1")))?;
            let name = cell(condition, "condition")?;
            name.parse::<pushoff_proto::Condition>().map_err(|e| err(line, format!("condition: {e}")))?;
            let sex_text = cell(sex, "sex")?;
            let sex_value: pushoff_proto::Sex =
                sex_text.parse().map_err(|_| err(line, format!("sex = {sex_text:?} must be female or male")))?;
            let file = base.join(cell(file, "file")?);
            let (id, mass_kg, height_m) =
                (cell(subject, "subject")?.to_owned(), number(mass, "mass_kg")?, number(height, "height_m")?);
            // The subject as the import will check it, so that a bad row stops the sheet before
            // anything is written.
            pushoff_proto::Subject { id: id.clone(), mass_kg, height_m, sex: sex_value }
                .validate()
                .map_err(|e| err(line, e.to_string()))?;
            trials.push(Trial {
                line,
                file,
                subject: SubjectMap { id, mass_kg: Some(mass_kg), height_m, sex: sex_text.to_owned() },
                condition: ConditionMap { name: name.to_owned(), repetition: rep },
            });
        }
        if trials.is_empty() {
            return Err(err(header_line, "no trials below the header".into()));
        }
        Ok(TrialSheet { trials })
    }
}
