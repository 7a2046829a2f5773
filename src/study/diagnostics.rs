//! Error messages for scenario files: where a key is, and what was probably meant.

use crate::error::Error;

/// Formats a TOML/serde error with its location and, for an unknown key, a "did you mean".
pub fn describe_toml_error(e: &toml::de::Error, text: &str) -> String {
    let msg = e.message().trim().to_string();
    let (location, key) = match e.span() {
        Some(span) => {
            let (line, col) = line_col(text, span.start);
            (format!("line {line}, column {col}: "), key_at(text, line))
        }
        None => (String::new(), None),
    };
    // serde names the key for unknown fields itself; for type and value errors, name it here.
    let key = match key {
        Some(k) if !msg.contains('`') || msg.starts_with("invalid") => format!("`{k}`: "),
        _ => String::new(),
    };
    let hint = suggestion(&msg)
        .map(|s| format!(" (did you mean `{s}`?)"))
        .unwrap_or_default();
    format!("{location}{key}{msg}{hint}")
}

/// The dotted key written on 1-based `line` (`table.key`), if that line is a `key = value` line.
fn key_at(text: &str, line: usize) -> Option<String> {
    let mut table = String::new();
    for (i, l) in text.lines().enumerate() {
        let t = l.trim_start();
        if let Some(h) = header(t) {
            table = h;
        } else if i + 1 == line {
            let (k, _) = t.split_once('=')?;
            let k = k.trim().trim_matches('"');
            return Some(if table.is_empty() {
                k.to_string()
            } else {
                format!("{table}.{k}")
            });
        }
        if i + 1 >= line {
            break;
        }
    }
    None
}

/// The table name of a `[table]` or `[[table]]` header line.
fn header(line: &str) -> Option<String> {
    let h = line.strip_prefix('[')?;
    Some(
        h.trim_start_matches('[')
            .split(']')
            .next()
            .unwrap_or("")
            .trim()
            .to_string(),
    )
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// For serde's "unknown field `x`, expected one of `a`, `b`" (or "unknown variant"), the closest
/// expected name by edit distance, if it is close enough to be a typo.
pub(crate) fn suggestion(msg: &str) -> Option<String> {
    let unknown = msg
        .strip_prefix("unknown field `")
        .or_else(|| msg.strip_prefix("unknown variant `"))?;
    let (word, rest) = unknown.split_once('`')?;
    let candidates: Vec<&str> = rest.split('`').skip(1).step_by(2).collect();
    let (best, dist) = candidates
        .iter()
        .map(|c| (*c, edit_distance(word, c)))
        .min_by_key(|(_, d)| *d)?;
    (dist <= (word.len().max(3) / 3 + 1)).then(|| best.to_string())
}

/// Levenshtein distance.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// Turns a validation error on a dotted field (e.g. `simulation.step`) into a scenario error
/// that names the file and, when the key is written in it, its line and column.
pub fn locate(e: Error, text: &str, origin: &str) -> Error {
    let field = match &e {
        Error::InvalidParameter { field, .. } | Error::DimensionMismatch { field, .. } => {
            field.clone()
        }
        _ => return e,
    };
    let location = find_key(text, &field)
        .map(|(l, c)| format!("line {l}, column {c}: "))
        .unwrap_or_else(|| "(value not in the file: a default or a derived value) ".to_string());
    Error::Scenario {
        path: origin.to_string(),
        message: format!("{location}{e}"),
    }
}

/// Finds `key` of table `a.b` (the dotted field without any `[i]` index) in TOML text by a
/// line scan that tracks `[table]` headers; handles the plain `key = value` layout that
/// scenario files use.
fn find_key(text: &str, field: &str) -> Option<(usize, usize)> {
    let field = field.split('[').next().unwrap_or(field);
    let (table, key) = match field.rsplit_once('.') {
        Some((t, k)) => (t, k),
        None => ("", field),
    };
    let mut current = String::new();
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        if let Some(h) = header(trimmed) {
            current = h;
            if current == field {
                return Some((i + 1, line.len() - trimmed.len() + 1));
            }
            continue;
        }
        let Some((k, _)) = trimmed.split_once('=') else {
            continue;
        };
        let k = k.trim().trim_matches('"');
        let full = if current.is_empty() {
            k.to_string()
        } else {
            format!("{current}.{k}")
        };
        if full == field || (current == table && k == key) {
            let col = line.len() - trimmed.len() + 1;
            return Some((i + 1, col));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typos_get_a_suggestion() {
        assert_eq!(
            suggestion("unknown field `lenght`, expected one of `length`, `density`"),
            Some("length".to_string())
        );
        assert_eq!(
            suggestion("unknown field `zzzzzzzz`, expected `length` or `density`"),
            None
        );
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn keys_are_found_with_their_line() {
        let text = "# c\n[arm]\nlength = 1\n\n[simulation]\n  step = 2\n";
        assert_eq!(find_key(text, "simulation.step"), Some((6, 3)));
        assert_eq!(find_key(text, "arm.length"), Some((3, 1)));
        assert_eq!(find_key(text, "arm.density"), None);
    }
}
