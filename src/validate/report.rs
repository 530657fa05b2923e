//! The validation report: a table on the terminal, `validation.md`,
//! `validation.csv` and a figure (`validation.png`, `.svg`) of every
//! check's difference as a fraction of what it is allowed.

use super::{Check, Outcome, Reference};
use crate::error::DataError;
use crate::io::write_atomic;
use crate::plot::chart::{self, Figure, Panel, Series};
use std::path::{Path, PathBuf};

fn number(x: f64, digits: usize) -> String {
    if x.is_finite() {
        format!("{x:.digits$}")
    } else {
        "-".into()
    }
}

fn digits(x: f64) -> usize {
    if x.abs() >= 10.0 {
        2
    } else {
        4
    }
}

/// `value +- error` (or the claim's verdict).
pub fn value_text(c: &Check) -> String {
    match c.reference {
        Reference::Claim => match c.outcome {
            Outcome::Pass => "holds".into(),
            Outcome::Fail => "does not hold".into(),
            Outcome::NoData => "-".into(),
        },
        _ if !c.value.is_finite() => "-".into(),
        // A statistic without an error of its own (the seeds' chi2/dof).
        _ if c.error == 0.0 => number(c.value, digits(c.value)),
        _ => {
            let d = digits(c.value);
            format!("{} +- {}", number(c.value, d), number(c.error, d))
        }
    }
}

pub fn reference_text(c: &Check) -> String {
    match c.reference {
        Reference::Value { mean, error } => {
            let d = digits(mean);
            format!("{} +- {}", number(mean, d), number(error, d))
        }
        Reference::Range { low, high } if !(low.is_finite() && high.is_finite()) => "-".into(),
        Reference::Range { low, high } => {
            // As published where it is short (0.1 to 0.12), else 3 decimals.
            let show = |x: f64| {
                let short = x.to_string();
                if short.len() <= 6 {
                    short
                } else {
                    format!("{x:.3}")
                }
            };
            format!("{} to {}", show(low), show(high))
        }
        Reference::Claim => "the paper".into(),
    }
}

pub fn tolerance_text(c: &Check) -> String {
    match c.reference {
        Reference::Value { .. } => format!(
            "{} sigma or {}%",
            super::SIGMAS,
            number(100.0 * c.tolerance, 1)
        ),
        Reference::Range { .. } if c.error == 0.0 => "must lie in range".into(),
        Reference::Range { .. } => format!("in range or {} sigma", super::RANGE_SIGMAS),
        Reference::Claim => "-".into(),
    }
}

const HEADER: [&str; 9] = [
    "group",
    "case",
    "quantity",
    "rodflow",
    "reference",
    "diff (sigma)",
    "diff (%)",
    "tolerance",
    "result",
];

fn cells(c: &Check) -> [String; 9] {
    [
        c.group.to_string(),
        c.case.clone(),
        c.quantity.clone(),
        value_text(c),
        reference_text(c),
        number(c.sigmas(), 1),
        number(100.0 * c.relative(), 2),
        tolerance_text(c),
        c.outcome.label().to_string(),
    ]
}

/// The table as aligned text.
pub fn text(checks: &[Check]) -> String {
    let rows: Vec<[String; 9]> = checks.iter().map(cells).collect();
    let mut width = HEADER.map(str::len);
    for r in &rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let line = |r: &[String]| {
        r.iter()
            .zip(&width)
            .map(|(c, w)| format!("{c:<w$}"))
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_string()
    };
    let mut out = line(&HEADER.map(String::from));
    out.push('\n');
    for r in &rows {
        out.push_str(&line(r));
        out.push('\n');
    }
    out
}

/// Counts of passed, failed and unjudged checks.
pub fn counts(checks: &[Check]) -> (usize, usize, usize) {
    let n = |o| checks.iter().filter(|c| c.outcome == o).count();
    (n(Outcome::Pass), n(Outcome::Fail), n(Outcome::NoData))
}

/// Write `validation.md`, `validation.csv` and the figure into `dir`.
pub fn write(dir: &Path, checks: &[Check], title: &str) -> Result<Vec<PathBuf>, DataError> {
    std::fs::create_dir_all(dir).map_err(DataError::write(dir))?;
    let (pass, fail, none) = counts(checks);
    let mut md = format!(
        "# {title}\n\n{pass} passed, {fail} failed, {none} without data.\n\n\
         A value check passes within max({} combined standard errors, the tolerance); a range \
         within it or {} standard errors of it; a claim when it holds on the runs. \"diff \
         (sigma)\" is the difference in combined standard errors (from the nearest end of a \
         range).\n\n| # | {} |\n|---|{}|\n",
        super::SIGMAS,
        super::RANGE_SIGMAS,
        HEADER.join(" | "),
        HEADER.map(|_| "---").join("|"),
    );
    for (k, c) in checks.iter().enumerate() {
        md.push_str(&format!("| {} | {} |\n", k + 1, cells(c).join(" | ")));
    }
    md.push_str("\n## Notes\n\n");
    for (k, c) in checks.iter().enumerate() {
        if !c.note.is_empty() {
            md.push_str(&format!(
                "{}. {} / {} / {}: {}\n",
                k + 1,
                c.group,
                c.case,
                c.quantity,
                c.note
            ));
        }
    }
    let mut written = Vec::new();
    let path = dir.join("validation.md");
    write_atomic(&path, md.as_bytes()).map_err(DataError::write(&path))?;
    written.push(path);

    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "group",
        "case",
        "quantity",
        "value",
        "error",
        "reference",
        "reference_error",
        "range_low",
        "range_high",
        "sigmas",
        "relative",
        "tolerance",
        "result",
        "note",
    ])
    .expect("in memory");
    for c in checks {
        let (r, re, lo, hi) = match c.reference {
            Reference::Value { mean, error } => (mean, error, f64::NAN, f64::NAN),
            Reference::Range { low, high } => (f64::NAN, f64::NAN, low, high),
            Reference::Claim => (f64::NAN, f64::NAN, f64::NAN, f64::NAN),
        };
        let f = |x: f64| {
            if x.is_finite() {
                x.to_string()
            } else {
                String::new()
            }
        };
        w.write_record([
            c.group.to_string(),
            c.case.clone(),
            c.quantity.clone(),
            f(c.value),
            f(c.error),
            f(r),
            f(re),
            f(lo),
            f(hi),
            f(c.sigmas()),
            f(c.relative()),
            f(c.tolerance),
            c.outcome.label().to_string(),
            c.note.clone(),
        ])
        .expect("in memory");
    }
    let path = dir.join("validation.csv");
    write_atomic(&path, &w.into_inner().expect("in memory")).map_err(DataError::write(&path))?;
    written.push(path);
    written.extend(figure(dir, checks, title)?);
    Ok(written)
}

/// Every judged check's difference over what it is allowed, by check
/// number: inside the band |x| <= 1 passes.
fn figure(dir: &Path, checks: &[Check], title: &str) -> Result<Vec<PathBuf>, DataError> {
    let mut panel = Panel::new(
        "difference / allowed difference (|x| <= 1 passes; claims: 0 holds, 2 fails)",
        "check (numbered as in validation.md)",
        "difference / allowed",
    );
    let mut by = |outcome: Outcome, label: &str, colour: usize| {
        let pts: Vec<(f64, f64, f64)> = checks
            .iter()
            .enumerate()
            .filter(|(_, c)| c.outcome == outcome)
            .map(|(k, c)| ((k + 1) as f64, c.normalised().clamp(-3.0, 3.0), f64::NAN))
            .filter(|p| p.1.is_finite())
            .collect();
        if !pts.is_empty() {
            panel.series.push(Series::markers(label, colour, pts));
        }
    };
    by(Outcome::Pass, "pass", 2);
    by(Outcome::Fail, "fail", 3);
    let n = checks.len().max(1) as f64;
    for y in [-1.0, 1.0] {
        panel
            .series
            .push(Series::line("", 7, vec![(0.5, y), (n + 0.5, y)]).dashed());
    }
    if !panel.has_data() {
        return Ok(Vec::new());
    }
    chart::register_font();
    chart::save(
        &Figure {
            title: title.to_string(),
            panels: vec![panel],
            columns: 1,
            panel_size: (900, 420),
        },
        &dir.join("validation"),
    )
}
