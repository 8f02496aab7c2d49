//! Reports: the metrics table (markdown, with intervals) of one or more runs, and plots.

use crate::runner::MetricsFile;

/// Columns of the metrics table: `(metrics.json key, header)`.
pub const TABLE_COLUMNS: &[(&str, &str)] = &[
    ("SR", "SR"),
    ("SPL", "SPL"),
    ("OSR", "OSR"),
    ("nDTW", "nDTW"),
    ("SDTW", "SDTW"),
    ("SR@1m", "SR@1m"),
    ("SPL@1m", "SPL@1m"),
    ("NE", "NE (m)"),
    ("TL", "TL (m)"),
    ("steps", "steps"),
];

fn cell(m: &MetricsFile, key: &str) -> String {
    let v = m.means.get(key).copied().unwrap_or(f64::NAN);
    let (digits, iv) = match key {
        "NE" | "TL" | "steps" => (1, m.ci95.get(key)),
        _ => (2, m.ci95.get(key)),
    };
    match iv {
        Some([lo, hi]) => format!("{v:.digits$} [{lo:.digits$}, {hi:.digits$}]"),
        None => format!("{v:.digits$}"),
    }
}

/// A markdown table, one row per run: means with their bootstrap intervals, and the OSR − SR
/// gap.
pub fn metrics_table(runs: &[(String, MetricsFile)]) -> String {
    let mut out = String::from("| method | episodes |");
    let mut rule = String::from("|---|---:|");
    for (_, h) in TABLE_COLUMNS {
        out.push_str(&format!(" {h} |"));
        rule.push_str("---:|");
    }
    out.push_str(" OSR−SR |\n");
    rule.push_str("---:|\n");
    out.push_str(&rule);
    for (name, m) in runs {
        out.push_str(&format!("| {name} | {} |", m.episodes));
        for (k, _) in TABLE_COLUMNS {
            out.push_str(&format!(" {} |", cell(m, k)));
        }
        out.push_str(&format!(" {:.2} |\n", m.sr_osr_gap));
    }
    out
}
