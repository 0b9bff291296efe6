//! Table I rows (the paper's and ours) as CSV and Markdown.

use std::fmt::Write as _;

use pushoff_proto::{Condition, Speed};

/// The paper's Table I, as shipped in `../shared/reference/table1.csv` (copied into the crate).
pub const PAPER_TABLE1_CSV: &str = include_str!("../data/table1.csv");

/// The columns of Table I, in order (the header of `table1.csv`).
pub const TABLE1_COLUMNS: [&str; 11] = [
    "speed",
    "entry_deg",
    "exit_deg",
    "fw_max_mean_N",
    "fw_max_max_N",
    "jn_mean_Ns",
    "jn_std_Ns",
    "dptn_mean_Ns",
    "dptn_std_Ns",
    "ratio_mean_pct",
    "ratio_std_pct",
];

/// One row of Table I.
#[derive(Debug, Clone, PartialEq)]
pub struct Table1Row {
    /// The condition.
    pub condition: Condition,
    /// Mean over pushes of the peak wall force, N.
    pub fw_max_mean_n: f64,
    /// Largest peak wall force of any push, N.
    pub fw_max_max_n: f64,
    /// Mean normal wall impulse J_n, N s.
    pub jn_mean_n_s: f64,
    /// Its standard deviation.
    pub jn_std_n_s: f64,
    /// Mean normal momentum change Delta p_tn, N s.
    pub dptn_mean_n_s: f64,
    /// Its standard deviation.
    pub dptn_std_n_s: f64,
    /// Mean of the per-push ratio J_n / Delta p_tn, %.
    pub ratio_mean_pct: f64,
    /// Its standard deviation.
    pub ratio_std_pct: f64,
}

/// A CSV that does not have Table I's shape.
#[derive(Debug, thiserror::Error)]
#[error("table1 line {line}: {why}")]
pub struct TableParseError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub why: String,
}

impl Table1Row {
    fn values(&self) -> [f64; 8] {
        [
            self.fw_max_mean_n,
            self.fw_max_max_n,
            self.jn_mean_n_s,
            self.jn_std_n_s,
            self.dptn_mean_n_s,
            self.dptn_std_n_s,
            self.ratio_mean_pct,
            self.ratio_std_pct,
        ]
    }
}

/// Parses a Table I CSV with exactly [`TABLE1_COLUMNS`].
pub fn parse_table1(csv: &str) -> Result<Vec<Table1Row>, TableParseError> {
    let mut lines = csv.lines().enumerate().filter(|(_, l)| !l.trim().is_empty());
    let Some((_, header)) = lines.next() else {
        return Err(TableParseError { line: 1, why: "empty file".into() });
    };
    let cols: Vec<&str> = header.split(',').map(str::trim).collect();
    if cols != TABLE1_COLUMNS {
        return Err(TableParseError { line: 1, why: format!("header {cols:?} is not {TABLE1_COLUMNS:?}") });
    }
    lines
        .map(|(i, l)| {
            let bad = |why: String| TableParseError { line: i + 1, why };
            let f: Vec<&str> = l.split(',').map(str::trim).collect();
            if f.len() != TABLE1_COLUMNS.len() {
                return Err(bad(format!("{} fields, expected {}", f.len(), TABLE1_COLUMNS.len())));
            }
            let speed: Speed = f[0].parse().map_err(|e: pushoff_proto::ProtoError| bad(e.to_string()))?;
            let num = |k: usize| {
                f[k].parse::<f64>().map_err(|_| bad(format!("{} = {:?} is not a number", TABLE1_COLUMNS[k], f[k])))
            };
            let condition = Condition::new(speed, num(1)?, num(2)?).map_err(|e| bad(e.to_string()))?;
            Ok(Table1Row {
                condition,
                fw_max_mean_n: num(3)?,
                fw_max_max_n: num(4)?,
                jn_mean_n_s: num(5)?,
                jn_std_n_s: num(6)?,
                dptn_mean_n_s: num(7)?,
                dptn_std_n_s: num(8)?,
                ratio_mean_pct: num(9)?,
                ratio_std_pct: num(10)?,
            })
        })
        .collect()
}

/// The paper's Table I rows.
pub fn paper_table1() -> Vec<Table1Row> {
    // The embedded file is fixed at compile time and covered by a test.
    parse_table1(PAPER_TABLE1_CSV).unwrap_or_default()
}

/// The paper's row for `condition`, if the study has it.
pub fn paper_row(condition: &Condition) -> Option<Table1Row> {
    paper_table1().into_iter().find(|r| r.condition.same_as(condition, 1e-9))
}

/// Writes rows as CSV with exactly [`TABLE1_COLUMNS`].
pub fn table1_csv(rows: &[Table1Row]) -> String {
    let mut s = TABLE1_COLUMNS.join(",");
    s.push('\n');
    for r in rows {
        let v = r.values();
        let _ = writeln!(
            s,
            "{},{},{},{:.1},{:.1},{:.1},{:.1},{:.1},{:.1},{:.1},{:.1}",
            r.condition.speed,
            r.condition.entry_deg,
            r.condition.exit_deg,
            v[0],
            v[1],
            v[2],
            v[3],
            v[4],
            v[5],
            v[6],
            v[7]
        );
    }
    s
}

/// Relative difference of `ours` from `paper`, in percent.
pub fn rel_diff_pct(ours: f64, paper: f64) -> f64 {
    if paper == 0.0 { f64::NAN } else { 100.0 * (ours - paper) / paper }
}

/// Markdown: each of our rows beside the paper's, with relative differences, and a summary of the
/// worst difference per calibrated column.
pub fn table1_markdown(rows: &[Table1Row], source: &str, settings: &[String]) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Table I: ours beside the paper's\n");
    let _ = writeln!(s, "Recordings: {source}.\n");
    let _ = writeln!(s, "Analysis settings: {}.\n", settings.join("; "));
    let _ = writeln!(
        s,
        "Each cell is ours / paper (relative difference). F = peak wall force per push (N), J_n = normal wall impulse (N s), \
         Dp_tn = normal momentum change (N s), ratio = J_n / Dp_tn (%).\n"
    );
    let _ = writeln!(s, "| speed | in | out | F mean | F max | J_n mean (std) | Dp_tn mean (std) | ratio mean (std) |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    let mut worst: [(f64, String); 3] = Default::default();
    for r in rows {
        let Some(p) = paper_row(&r.condition) else {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:.1} | {:.1} | {:.1} ({:.1}) | {:.1} ({:.1}) | {:.1} ({:.1}) |",
                r.condition.speed,
                r.condition.entry_deg,
                r.condition.exit_deg,
                r.fw_max_mean_n,
                r.fw_max_max_n,
                r.jn_mean_n_s,
                r.jn_std_n_s,
                r.dptn_mean_n_s,
                r.dptn_std_n_s,
                r.ratio_mean_pct,
                r.ratio_std_pct
            );
            continue;
        };
        let d = |a: f64, b: f64| format!("{a:.1} / {b:.1} ({:+.1} %)", rel_diff_pct(a, b));
        for (k, (a, b)) in
            [(r.fw_max_mean_n, p.fw_max_mean_n), (r.jn_mean_n_s, p.jn_mean_n_s), (r.dptn_mean_n_s, p.dptn_mean_n_s)]
                .into_iter()
                .enumerate()
        {
            let rd = rel_diff_pct(a, b).abs();
            if rd > worst[k].0 {
                worst[k] = (rd, r.condition.name());
            }
        }
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} ({:.1} / {:.1}) | {} ({:.1} / {:.1}) | {} ({:.1} / {:.1}) |",
            r.condition.speed,
            r.condition.entry_deg,
            r.condition.exit_deg,
            d(r.fw_max_mean_n, p.fw_max_mean_n),
            d(r.fw_max_max_n, p.fw_max_max_n),
            d(r.jn_mean_n_s, p.jn_mean_n_s),
            r.jn_std_n_s,
            p.jn_std_n_s,
            d(r.dptn_mean_n_s, p.dptn_mean_n_s),
            r.dptn_std_n_s,
            p.dptn_std_n_s,
            d(r.ratio_mean_pct, p.ratio_mean_pct),
            r.ratio_std_pct,
            p.ratio_std_pct,
        );
    }
    let _ = writeln!(s, "\nLargest relative difference of the means:\n");
    for (k, name) in ["peak force", "J_n", "Dp_tn"].iter().enumerate() {
        let _ = writeln!(s, "- {name}: {:.1} % ({})", worst[k].0, worst[k].1);
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_table_parses_and_round_trips() {
        let rows = paper_table1();
        assert_eq!(rows.len(), 18);
        let grid = Condition::study_grid();
        for (r, c) in rows.iter().zip(&grid) {
            assert_eq!(&r.condition, c);
        }
        assert!((rows[0].fw_max_mean_n - 141.2).abs() < 1e-9);
        let again = parse_table1(&table1_csv(&rows)).unwrap();
        assert_eq!(again, rows);
        assert!(parse_table1("speed,entry\n").unwrap_err().to_string().contains("header"));
        let md = table1_markdown(&rows, "paper", &[]);
        assert!(md.contains("(+0.0 %)"));
    }
}
