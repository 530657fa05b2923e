//! Configuration errors as miette diagnostics: the message, and where the
//! bad value is, in the file or among the `--set` arguments.

use crate::config::overrides::locate;
use crate::error::ConfigError;
use miette::{LabeledSpan, MietteDiagnostic, NamedSource, Report};

/// Where a configuration came from.
pub struct Source<'a> {
    /// Shown name: the file's path or "the built-in default".
    pub name: String,
    /// The TOML text ("" for the built-in default).
    pub text: &'a str,
    /// The `--set KEY=VALUE` arguments, in order.
    pub sets: &'a [String],
}

const HELP: &str = "`rodflow config` prints every key with its default and meaning";

/// The `--set` arguments as one line, and the byte range of each.
fn set_line(sets: &[String]) -> (String, Vec<std::ops::Range<usize>>) {
    let mut line = String::new();
    let mut ranges = Vec::new();
    for s in sets {
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str("--set ");
        let start = line.len();
        line.push_str(s);
        ranges.push(start..line.len());
    }
    (line, ranges)
}

/// A report for `error`, pointing at its place when it can be found.
pub fn report(error: &ConfigError, source: &Source) -> Report {
    let message = error.to_string();
    let diag = |label: &str, span: std::ops::Range<usize>| {
        MietteDiagnostic::new(message.clone())
            .with_help(HELP)
            .with_label(LabeledSpan::at(span, label.to_string()))
    };
    let (line, ranges) = set_line(source.sets);
    let in_sets = |diag: MietteDiagnostic| {
        Report::new(diag).with_source_code(NamedSource::new("command line", line.clone()))
    };
    let in_file = |diag: MietteDiagnostic| {
        Report::new(diag).with_source_code(NamedSource::new(
            source.name.clone(),
            source.text.to_string(),
        ))
    };
    match error {
        ConfigError::Parse {
            message: short,
            span: Some(span),
            ..
        } => {
            let d = MietteDiagnostic::new(format!("invalid configuration in {}", source.name))
                .with_help(HELP)
                .with_label(LabeledSpan::at(span.clone(), short.clone()));
            in_file(d)
        }
        ConfigError::OutOfRange { key, allowed, .. } => {
            let label = if allowed.len() <= 60 {
                format!("allowed: {allowed}")
            } else {
                "out of range".to_string()
            };
            // The last --set of this key wins, so it is the one to blame.
            let from_set = source
                .sets
                .iter()
                .zip(&ranges)
                .rev()
                .find(|(s, _)| s.split_once('=').map(|(k, _)| k.trim()) == Some(key.as_str()));
            if let Some((s, r)) = from_set {
                let eq = s.find('=').map_or(0, |k| k + 1);
                return in_sets(diag(&label, r.start + eq..r.end));
            }
            match locate(source.text, key) {
                Some(span) => in_file(diag(&label, span)),
                None => Report::new(MietteDiagnostic::new(message).with_help(HELP)),
            }
        }
        ConfigError::Override { arg, .. } => {
            match source.sets.iter().zip(&ranges).find(|(s, _)| *s == arg) {
                Some((_, r)) => in_sets(diag("here", r.clone())),
                None => Report::new(MietteDiagnostic::new(message).with_help(HELP)),
            }
        }
        _ => Report::new(MietteDiagnostic::new(message).with_help(HELP)),
    }
}

/// Render a report as plain text (no colours), as a terminal would show it.
pub fn render(report: &Report) -> String {
    let mut out = String::new();
    miette::GraphicalReportHandler::new_themed(miette::GraphicalTheme::unicode_nocolor())
        .with_width(100)
        .render_report(&mut out, report.as_ref())
        .expect("render to string");
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::overrides::resolve;

    fn shown(text: &str, sets: &[String]) -> String {
        let e = resolve(text, sets).unwrap_err();
        render(&report(
            &e,
            &Source {
                name: "bad.toml".into(),
                text,
                sets,
            },
        ))
    }

    #[test]
    fn out_of_range_value_is_shown_in_its_line() {
        let out = shown("[contact]\nfriction = -0.1\n", &[]);
        assert!(out.contains("bad.toml:2:"), "{out}");
        assert!(out.contains("friction = -0.1"), "{out}");
        assert!(out.contains("allowed: mu_p >= 0"), "{out}");
    }

    #[test]
    fn wrong_type_is_shown_in_its_line() {
        let out = shown("[particles]\ncount = \"many\"\n", &[]);
        assert!(out.contains("bad.toml:2:"), "{out}");
        assert!(out.contains("count = \"many\""), "{out}");
    }

    #[test]
    fn bad_override_points_at_the_argument() {
        let sets = vec![
            "run.strain=5".to_string(),
            "contact.restitution=2".to_string(),
        ];
        let out = shown("", &sets);
        assert!(out.contains("command line"), "{out}");
        assert!(out.contains("--set contact.restitution=2"), "{out}");
        assert!(out.contains("allowed: 0 < e <= 1"), "{out}");
    }
}
