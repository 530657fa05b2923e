//! Reading a configuration: TOML text, then `--set KEY=VALUE` overrides on
//! dotted paths, then validation.

use super::Config;
use crate::error::ConfigError;
use serde::Deserialize;

/// Parse `text`, apply `sets` (each `section.key=value`, the value read as a
/// TOML value or else as a string) and validate.
pub fn resolve(text: &str, sets: &[String]) -> Result<Config, ConfigError> {
    // Parse the file on its own first, so errors point at its lines.
    let _: Config = toml::from_str(text).map_err(|e| parse_error(text, e))?;
    let file: toml::Table = toml::from_str(text).map_err(|e| parse_error(text, e))?;
    let mut table = file.clone();
    for set in sets {
        apply(&mut table, set)?;
    }
    let config = match Config::deserialize(table) {
        Ok(c) => c,
        Err(e) => return Err(blame(file, sets, e)),
    };
    config.validate()?;
    Ok(config)
}

/// Check that every `--set` is `section.key=value` (without reading any
/// configuration): run first, so that `--set particles.count 300`, whose
/// value the command line takes for the configuration file, is reported as
/// the bad `--set` it is rather than as a file that cannot be read.
pub fn check_syntax(sets: &[String]) -> Result<(), ConfigError> {
    let mut scratch = toml::Table::new();
    for set in sets {
        if !set.contains('=') {
            return Err(ConfigError::Override {
                arg: set.clone(),
                message: format!(
                    "expected KEY=VALUE, e.g. {} (with a space instead of `=`, the value is \
                     taken for the configuration file)",
                    if set.contains('.') {
                        format!("{set}=VALUE")
                    } else {
                        "contact.friction=0.2".to_string()
                    }
                ),
            });
        }
        apply(&mut scratch, set)?;
    }
    Ok(())
}

/// The `--set` that made the typed configuration fail: the first after
/// which the file with the sets so far no longer reads.
fn blame(mut table: toml::Table, sets: &[String], error: toml::de::Error) -> ConfigError {
    for set in sets {
        if apply(&mut table, set).is_ok() {
            if let Err(e) = Config::deserialize(table.clone()) {
                let key = set.split_once('=').map(|(k, _)| k.trim());
                return ConfigError::Override {
                    arg: set.clone(),
                    message: explain(e.message(), key),
                };
            }
        }
    }
    ConfigError::Override {
        arg: sets.join(" "),
        message: error.message().to_string(),
    }
}

fn parse_error(text: &str, e: toml::de::Error) -> ConfigError {
    let key = e.span().and_then(|s| key_at(text, s.start));
    let message = explain(e.message(), key.as_deref());
    ConfigError::Parse {
        detail: e.to_string().replace(e.message(), &message),
        message,
        span: e.span(),
        key,
    }
}

/// A deserialiser's message in the words of the configuration: the key
/// named with its section, the type as a physicist writes it ("a whole
/// number", not "usize"), the allowed range of the key (from
/// [`super::keys::KEYS`]) and what was found instead.
pub fn explain(message: &str, key: Option<&str>) -> String {
    if let (Some(rest), Some(key)) = (message.strip_prefix("unknown field `"), key) {
        if let Some((_, rest)) = rest.split_once('`') {
            return format!("unknown key `{key}`{rest}");
        }
    }
    let Some(rest) = message
        .strip_prefix("invalid type: ")
        .or_else(|| message.strip_prefix("invalid value: "))
    else {
        return message.to_string();
    };
    let Some((found, expected)) = rest.rsplit_once(", expected ") else {
        return message.to_string();
    };
    let (wanted, numeric) = match expected {
        "usize" | "u64" | "u32" | "u16" | "u8" => ("a whole number (0, 1, 2, ...)", true),
        "isize" | "i64" | "i32" | "i16" | "i8" => ("an integer", true),
        "f64" | "f32" => ("a number", true),
        "a boolean" => ("true or false (no quotes)", false),
        other => (other, false),
    };
    let quoted = |f: &str| -> Option<String> {
        let inner = f.strip_prefix("string \"")?.strip_suffix('"')?;
        Some(inner.to_string())
    };
    let found_words = match quoted(found) {
        Some(inner) if inner.trim().is_empty() => "nothing (an empty value)".to_string(),
        Some(inner) if numeric && inner.trim().parse::<f64>().is_ok() => {
            format!("the string \"{inner}\" (write numbers without quotes)")
        }
        Some(inner) => format!("the string \"{inner}\""),
        None => {
            // `integer `-5``, `floating point `1.5``, `boolean `true``.
            let value = found.split('`').nth(1).unwrap_or(found);
            match found.split_once(' ').map(|(kind, _)| kind) {
                Some("integer") | Some("floating") | Some("boolean") => value.to_string(),
                _ => found.to_string(),
            }
        }
    };
    let allowed = key
        .and_then(|k| super::keys::KEYS.iter().find(|x| x.dotted() == k))
        .and_then(|k| k.range.as_ref())
        .map(|r| r.allowed);
    let named = key.map(|k| format!("`{k}` ")).unwrap_or_default();
    match allowed {
        Some(a) => format!("{named}must be {wanted}, allowed: {a}; found {found_words}"),
        None => format!("{named}must be {wanted}; found {found_words}"),
    }
}

/// The dotted key (`section.name`) whose name or value covers byte `at`
/// of the TOML `text`, if any.
pub fn key_at(text: &str, at: usize) -> Option<String> {
    fn walk(table: &toml::de::DeTable, at: usize, prefix: &str) -> Option<String> {
        for (k, v) in table.iter() {
            let name = if prefix.is_empty() {
                k.get_ref().to_string()
            } else {
                format!("{prefix}.{}", k.get_ref())
            };
            if let toml::de::DeValue::Table(t) = v.get_ref() {
                if let Some(found) = walk(t, at, &name) {
                    return Some(found);
                }
                continue;
            }
            if k.span().contains(&at) || v.span().contains(&at) {
                return Some(name);
            }
        }
        None
    }
    let doc = toml::de::DeTable::parse(text).ok()?;
    walk(doc.get_ref(), at, "")
}

/// Byte range of the value of `section.key` in the TOML `text`, if it is
/// written there.
pub fn locate(text: &str, key: &str) -> Option<std::ops::Range<usize>> {
    let (section, name) = key.split_once('.')?;
    locate_path(text, &[section, name])
}

/// Byte range of the value at the table path `path` (table names, then
/// the key; dotted keys and `[a.b]` headers are nested tables) of `text`.
pub fn locate_path(text: &str, path: &[&str]) -> Option<std::ops::Range<usize>> {
    find_path(text, path).map(|(_, value)| value)
}

/// Byte range of the key itself (not its value) at the table path `path`.
pub fn locate_key_path(text: &str, path: &[&str]) -> Option<std::ops::Range<usize>> {
    find_path(text, path).map(|(key, _)| key)
}

/// The spans of the key and of the value at `path`.
fn find_path(
    text: &str,
    path: &[&str],
) -> Option<(std::ops::Range<usize>, std::ops::Range<usize>)> {
    let doc = toml::de::DeTable::parse(text).ok()?;
    let mut table = doc.get_ref();
    let (last, init) = path.split_last()?;
    let mut names = init.iter();
    while let Some(name) = names.next() {
        let (_, value) = table.iter().find(|(k, _)| k.get_ref().as_ref() == *name)?;
        let mut value = value.get_ref();
        // An array of tables (`[[a.b]]`): the next name is the index.
        if let toml::de::DeValue::Array(items) = value {
            let Some(index) = names.next() else {
                // The path ends at an entry: its whole table.
                let item = items.get(last.parse::<usize>().ok()?)?;
                return Some((item.span(), item.span()));
            };
            value = items.get(index.parse::<usize>().ok()?)?.get_ref();
        }
        let toml::de::DeValue::Table(t) = value else {
            return None;
        };
        table = t;
    }
    let (key, value) = table.iter().find(|(k, _)| k.get_ref().as_ref() == *last)?;
    Some((key.span(), value.span()))
}

fn apply(table: &mut toml::Table, set: &str) -> Result<(), ConfigError> {
    let bad = |message: &str| ConfigError::Override {
        arg: set.to_string(),
        message: message.to_string(),
    };
    let (key, value) = set
        .split_once('=')
        .ok_or_else(|| bad("expected KEY=VALUE, e.g. contact.friction=0.2"))?;
    let path: Vec<&str> = key.trim().split('.').collect();
    if path.len() != 2 || path.iter().any(|p| p.is_empty()) {
        return Err(bad("KEY must be section.key, e.g. particles.count"));
    }
    let value = value.trim();
    let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"));
    let parsed = match parsed {
        Some(v) => v,
        // Digits that are no TOML number: an integer too large for 64 bits.
        None if !value.is_empty()
            && value
                .trim_start_matches(['-', '+'])
                .bytes()
                .all(|b| b.is_ascii_digit()) =>
        {
            return Err(bad(&format!(
                "{value} is too large for an integer (at most {})",
                i64::MAX
            )))
        }
        None => toml::Value::String(value.to_string()),
    };
    let section = table
        .entry(path[0].to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let section = section
        .as_table_mut()
        .ok_or_else(|| bad("this section is not a table in the file"))?;
    section.insert(path[1].to_string(), parsed);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_replace_file_values() {
        let c = resolve(
            "[contact]\nfriction = 0.1\n",
            &["contact.friction=0.7".into(), "particles.count=100".into()],
        )
        .unwrap();
        assert_eq!(c.contact.friction, 0.7);
        assert_eq!(c.particles.count, 100);
    }

    #[test]
    fn unknown_override_key_is_named() {
        let e = resolve("", &["contact.fricton=0.7".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("fricton"), "{e}");
    }

    #[test]
    fn malformed_override_is_refused() {
        let e = resolve("", &["contact.friction".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("KEY=VALUE"), "{e}");
        let e = resolve("", &["friction=1".into()]).unwrap_err().to_string();
        assert!(e.contains("section.key"), "{e}");
    }

    #[test]
    fn a_wrong_type_is_blamed_on_its_own_set() {
        let sets = [
            "run.strain=3".to_string(),
            "contact.friction=abc".to_string(),
        ];
        match resolve("", &sets).unwrap_err() {
            ConfigError::Override { arg, .. } => assert_eq!(arg, "contact.friction=abc"),
            e => panic!("{e}"),
        }
        let e = resolve("", &["particles.count=99999999999999999999".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("too large for an integer"), "{e}");
    }

    #[test]
    fn values_are_located_in_the_file() {
        let text = "# c\n[contact]\nfriction = -0.5 # bad\n[run]\nstrain = 3.0\n";
        let r = locate(text, "contact.friction").unwrap();
        assert_eq!(&text[r], "-0.5");
        let r = locate(text, "run.strain").unwrap();
        assert_eq!(&text[r], "3.0");
        assert!(locate(text, "run.seed").is_none());
    }

    #[test]
    fn type_errors_name_the_key_its_range_and_what_was_found() {
        match resolve("[particles]\ncount = \"300\"\n", &[]).unwrap_err() {
            ConfigError::Parse { message, key, .. } => {
                assert_eq!(key.as_deref(), Some("particles.count"));
                assert_eq!(
                    message,
                    "`particles.count` must be a whole number (0, 1, 2, ...), allowed: an \
                     integer >= 2; found the string \"300\" (write numbers without quotes)"
                );
            }
            e => panic!("{e}"),
        }
        let e = resolve("[particles]\ncount = -5\n", &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("allowed: an integer >= 2; found -5"), "{e}");
        assert!(!e.contains("usize"), "{e}");
        let e = resolve("", &["run.strain=".into()])
            .unwrap_err()
            .to_string();
        assert!(e.contains("`run.strain` must be a number"), "{e}");
        assert!(e.contains("found nothing"), "{e}");
        assert!(!e.contains("f64"), "{e}");
        match resolve("[particles]\ncuont = 3\n", &[]).unwrap_err() {
            ConfigError::Parse { message, key, .. } => {
                assert_eq!(key.as_deref(), Some("particles.cuont"));
                assert!(message.starts_with("unknown key `particles.cuont`, expected one of"));
            }
            e => panic!("{e}"),
        }
    }

    #[test]
    fn wrong_type_in_file_points_at_line() {
        let e = resolve("[particles]\n\ncount = \"many\"\n", &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 3"), "{e}");
    }
}
