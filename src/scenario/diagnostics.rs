//! Error messages for scenario files: where a key is, and what was probably meant.

use crate::error::Error;

/// Formats a TOML/serde error with its location and, for an unknown key, a "did you mean".
pub fn describe_toml_error(e: &toml::de::Error, text: &str) -> String {
    let msg = as_written(e.message().trim());
    let (location, key) = match e.span() {
        Some(span) => {
            let (line, col) = line_col(text, span.start);
            // A file with a key set twice is not TOML, so the key is read off the span.
            let key = key_at(text, line).or_else(|| {
                msg.starts_with("duplicate key")
                    .then(|| duplicated_key(text, span))
                    .flatten()
            });
            (format!("line {line}, column {col}: "), key)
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

/// serde's message with the numbers it quotes (`floating point `1000...0.0``, 309 digits for
/// 1e308) as a user would write them.
pub(crate) fn as_written(msg: &str) -> String {
    const QUOTE: &str = "floating point `";
    let mut out = String::with_capacity(msg.len());
    let mut rest = msg;
    while let Some(at) = rest.find(QUOTE) {
        let (head, tail) = rest.split_at(at + QUOTE.len());
        out.push_str(head);
        let end = tail.find('`').unwrap_or(tail.len());
        match tail[..end].parse::<f64>() {
            Ok(v) => out.push_str(&crate::format::written(v)),
            Err(_) => out.push_str(&tail[..end]),
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

/// The dotted key written on 1-based `line` (`table.key`, with parts that are not bare keys
/// quoted, as errors name fields), if a key is set on that line: the first one, so the outer
/// key of an inline table. None for text that is not TOML (the parser's message locates it).
fn key_at(text: &str, line: usize) -> Option<String> {
    let (from, to) = line_range(text, line)?;
    // toml_edit's recovery from some syntax errors panics ("setting a key should set a
    // prefix", found by the `scenario_toml` fuzz target): text that is not TOML is not handed
    // to it, and its error is located by the parser's span alone.
    toml::from_str::<toml::Table>(text).ok()?;
    key_offsets(text)
        .into_iter()
        .filter(|(_, offset)| (from..to).contains(offset) && text.as_bytes()[*offset] != b'[')
        .min_by_key(|(_, offset)| *offset)
        .map(|(path, _)| dotted(&path))
}

/// The key a "duplicate key" error's `span` covers, as written, after the table header above
/// it (`[control]` and `gain` give `control.gain`); None if the span is not a key on one line.
fn duplicated_key(text: &str, span: std::ops::Range<usize>) -> Option<String> {
    let written = text.get(span.clone())?.trim();
    if written.is_empty() || written.contains(['\n', '=', '[']) {
        return None;
    }
    let header = text[..span.start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .and_then(|l| l.trim_start_matches('[').split(']').next())
        .map(|t| t.trim().to_string());
    Some(match header {
        Some(table) if !table.is_empty() => format!("{table}.{written}"),
        _ => written.to_string(),
    })
}

/// The byte range of 1-based `line`, without its newline.
fn line_range(text: &str, line: usize) -> Option<(usize, usize)> {
    let mut start = 0;
    for _ in 1..line {
        start += text[start..].find('\n')? + 1;
    }
    let end = text[start..].find('\n').map_or(text.len(), |n| start + n);
    Some((start, end))
}

/// A key path as TOML writes it: parts joined by dots, quoted where they are not bare keys.
fn dotted(path: &[String]) -> String {
    let bare = |p: &str| {
        !p.is_empty()
            && p.bytes()
                .all(|c| c.is_ascii_alphanumeric() || c == b'_' || c == b'-')
    };
    path.iter()
        .map(|p| if bare(p) { p.clone() } else { format!("{p:?}") })
        .collect::<Vec<_>>()
        .join(".")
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
        // A derived quantity: located at the first of its keys that the file writes.
        Error::Derived { keys, .. } => match keys.iter().find(|(k, _)| find_key(text, k).is_some())
        {
            Some((k, _)) => k.clone(),
            None => keys.first().map(|(k, _)| k.clone()).unwrap_or_default(),
        },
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

/// Finds the dotted `field` (e.g. `simulation.step`, `design.mode_damping[1]`,
/// `sweep.parameters."plant.arm.payload_mass"`) in TOML text: the 1-based line and column of
/// the key that sets it, or of its `[table]` header. A trailing `[i]` index is ignored (the
/// list as a whole is located). Keys are compared part by part after unquoting, so
/// `"plant.arm.payload_mass"` is one part and `a.b = 1` under `[t]` sets `t.a.b`. Keys of
/// inline tables (`p = { "x.y" = { uniform = [0, 1] } }`) are found too. Without a key for
/// the field itself, the first key or header inside it (a table set only through its
/// sub-keys) is taken.
fn find_key(text: &str, field: &str) -> Option<(usize, usize)> {
    let target: Vec<String> = toml_edit::Key::parse(without_index(field))
        .ok()?
        .iter()
        .map(|k| k.get().to_string())
        .collect();
    let mut exact: Option<usize> = None;
    let mut inside: Option<usize> = None;
    for (path, offset) in key_offsets(text) {
        let slot = if path == target {
            &mut exact
        } else if path.starts_with(&target) {
            &mut inside
        } else {
            continue;
        };
        *slot = Some(slot.map_or(offset, |o| o.min(offset)));
    }
    exact.or(inside).map(|offset| line_col(text, offset))
}

/// `field` without a trailing `[i]` index outside quotes.
fn without_index(field: &str) -> &str {
    if let Some(open) = field.strip_suffix(']').and_then(|f| f.rfind('[')) {
        let digits = &field[open + 1..field.len() - 1];
        if !digits.is_empty() && digits.bytes().all(|b| b.is_ascii_digit()) {
            return &field[..open];
        }
    }
    field
}

/// Every key and header of a TOML document with its full path (unquoted parts) and the byte
/// offset where it is written: a header's `[`, the first part of a (dotted) key. Read with
/// `toml_edit`, whose parser bounds its nesting, and walked with an explicit stack, so that no
/// input can overflow the stack; the work is linear in the text. Empty for text that is not
/// TOML.
fn key_offsets(text: &str) -> Vec<(Vec<String>, usize)> {
    use toml_edit::{InlineTable, Item, Table, Value};
    enum Node<'a> {
        Table(&'a Table),
        Inline(&'a InlineTable),
    }
    /// A key, where it is written, and its item (of a table) or value (of an inline table).
    type Entry<'a> = (&'a str, Option<usize>, Option<&'a Item>, Option<&'a Value>);
    let Ok(doc) = toml_edit::Document::parse(text) else {
        return Vec::new();
    };
    let mut found = Vec::new();
    // (path, node, how many dotted parts precede the node's keys on their line)
    let mut stack: Vec<(Vec<String>, Node, usize)> =
        vec![(Vec::new(), Node::Table(doc.as_table()), 0)];
    while let Some((path, node, dotted_parts)) = stack.pop() {
        let entries: Vec<Entry> = match node {
            Node::Table(t) => t
                .iter()
                .map(|(k, item)| {
                    (
                        k,
                        t.key(k).and_then(|k| k.span()).map(|s| s.start),
                        Some(item),
                        None,
                    )
                })
                .collect(),
            Node::Inline(t) => t
                .iter()
                .map(|(k, v)| {
                    (
                        k,
                        t.key(k).and_then(|k| k.span()).map(|s| s.start),
                        None,
                        Some(v),
                    )
                })
                .collect(),
        };
        for (key, start, item, value) in entries {
            let mut p = path.clone();
            p.push(key.to_string());
            let at = start.map(|s| back_over_parts(text, s, dotted_parts));
            let value = value.or_else(|| item.and_then(Item::as_value));
            match (item, value) {
                (Some(Item::Table(sub)), _) if sub.is_dotted() => {
                    found.extend(at.map(|a| (p.clone(), a)));
                    stack.push((p, Node::Table(sub), dotted_parts + 1));
                }
                (Some(Item::Table(sub)), _) => {
                    // An implicit table (`a` of `[a.b]`) has no header of its own.
                    if !sub.is_implicit() {
                        found.extend(sub.span().map(|s| (p.clone(), s.start)));
                    }
                    stack.push((p, Node::Table(sub), 0));
                }
                (Some(Item::ArrayOfTables(a)), _) => {
                    for sub in a.iter() {
                        found.extend(sub.span().map(|s| (p.clone(), s.start)));
                        stack.push((p.clone(), Node::Table(sub), 0));
                    }
                }
                (_, Some(Value::InlineTable(sub))) => {
                    found.extend(at.map(|a| (p.clone(), a)));
                    let parts = if sub.is_dotted() { dotted_parts + 1 } else { 0 };
                    stack.push((p, Node::Inline(sub), parts));
                }
                (_, Some(_)) => found.extend(at.map(|a| (p, a))),
                _ => {}
            }
        }
    }
    found
}

/// From the offset of a key part, back over the `parts` dotted parts written before it on the
/// same line (`a . "b.c" . d`), to where the whole key starts.
fn back_over_parts(text: &str, mut pos: usize, parts: usize) -> usize {
    let b = text.as_bytes();
    let spaces = |mut i: usize| {
        while i > 0 && matches!(b[i - 1], b' ' | b'\t') {
            i -= 1;
        }
        i
    };
    for _ in 0..parts {
        let mut i = spaces(pos);
        if i == 0 || b[i - 1] != b'.' {
            return pos;
        }
        i = spaces(i - 1);
        if i == 0 {
            return pos;
        }
        match b[i - 1] {
            q @ (b'"' | b'\'') => match b[..i - 1].iter().rposition(|&c| c == q || c == b'\n') {
                Some(j) if b[j] == q => i = j,
                _ => return pos,
            },
            _ => {
                while i > 0 && (b[i - 1].is_ascii_alphanumeric() || matches!(b[i - 1], b'_' | b'-'))
                {
                    i -= 1;
                }
            }
        }
        pos = i;
    }
    pos
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The `scenario_toml` fuzz target's crash (minimised): a broken table header that made
    /// toml_edit panic while the error was located. Now an error with its location.
    #[test]
    fn a_broken_header_is_an_error_not_a_panic() {
        let text = "#s (the  run  s,\x0asa\x22 = {Fig. 4 is onein).\x0an.................\x01\x11\x00\x00'.............................................................`\x00\x00\x00 \x0a[condel 7\x00\x00\x00tke\x22 =r.4] }K =5otor voltage\x22\x0a\x0a[cond\x7f\x00\x00\x00\x00\x00\x00\x00ke\x22 =r";
        let e = crate::scenario::Scenario::from_toml(text, "crash.toml").unwrap_err();
        assert!(e.to_string().contains("crash.toml: line "), "{e}");
    }

    #[test]
    fn a_duplicate_key_is_named_with_its_table() {
        for (text, key, line) in [
            ("[control]\ngain = 1.0\ngain = 2.0\n", "`control.gain`", 3),
            ("name = \"a\"\nname = \"b\"\n", "`name`", 2),
            (
                "[simulation] # a comment\nstep = 1e-4\n\n  step = 2e-4\n",
                "`simulation.step`",
                4,
            ),
        ] {
            let e = crate::scenario::Scenario::from_toml(text, "dup.toml").unwrap_err();
            let m = e.to_string();
            assert!(m.contains(&format!("line {line}, ")), "{m}");
            assert!(m.contains(key) && m.contains("duplicate key"), "{m}");
        }
    }

    #[test]
    fn quoted_floats_are_shown_as_written() {
        let long = format!(
            "invalid type: floating point `1{}.0`, expected usize",
            "0".repeat(308)
        );
        assert_eq!(
            as_written(&long),
            "invalid type: floating point `1e308`, expected usize"
        );
        assert_eq!(
            as_written("floating point `0.5` and floating point `-inf`"),
            "floating point `0.5` and floating point `-inf`"
        );
        assert_eq!(as_written("floating point `x"), "floating point `x");
    }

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
    fn the_key_on_a_line_is_named_as_errors_name_fields() {
        let text = "[arm]\nlength = 1\n[sweep.parameters]\n\"plant.arm.payload_mass\" = { uniform = 3 }\n  'control.gain' = 1\n[simulation]\n";
        assert_eq!(key_at(text, 2).as_deref(), Some("arm.length"));
        assert_eq!(
            key_at(text, 4).as_deref(),
            Some("sweep.parameters.\"plant.arm.payload_mass\"")
        );
        assert_eq!(
            key_at(text, 5).as_deref(),
            Some("sweep.parameters.\"control.gain\"")
        );
        // A header line sets no key, and a line past the end has none.
        assert_eq!(key_at(text, 3), None);
        assert_eq!(key_at(text, 40), None);
    }

    #[test]
    fn keys_are_found_with_their_line() {
        let text = "# c\n[arm]\nlength = 1\n\n[simulation]\n  step = 2\n";
        assert_eq!(find_key(text, "simulation.step"), Some((6, 3)));
        assert_eq!(find_key(text, "arm.length"), Some((3, 1)));
        assert_eq!(find_key(text, "arm.density"), None);
    }

    #[test]
    fn quoted_keys_are_one_part_whatever_their_dots() {
        let field = "sweep.parameters.\"plant.arm.payload_mass\"";
        let text = "[sweep]\nsamples = 3\n[sweep.parameters]\n\"control.gain\" = { uniform = [0.1, 1] }\n  \"plant.arm.payload_mass\" = { uniform = [0, -1] }\n";
        assert_eq!(find_key(text, field), Some((5, 3)));
        // Literal quotes, and spaces around the dots of a header.
        let text = "[ sweep . parameters ]\n'plant.arm.payload_mass' = { uniform = [0, 1] }\n";
        assert_eq!(find_key(text, field), Some((2, 1)));
        // The same path written as a header of its own.
        let text = "[sweep.parameters.\"plant.arm.payload_mass\"]\nuniform = [0, 1]\n";
        assert_eq!(find_key(text, field), Some((1, 1)));
        assert_eq!(find_key(text, &format!("{field}.uniform")), Some((2, 1)));
        // Unquoted, the same letters are another key: plant, arm, payload_mass.
        let text = "[sweep.parameters.plant.arm]\npayload_mass = { uniform = [0, 1] }\n";
        assert_eq!(find_key(text, field), None);
        assert_eq!(
            find_key(text, "sweep.parameters.plant.arm.payload_mass"),
            Some((2, 1))
        );
        // An index inside the quotes is part of the key; outside them it is dropped.
        let text = "[sweep.grid]\n\"design.mode_frequency_scale[1]\" = [0.5, 1.0]\n";
        assert_eq!(
            find_key(text, "sweep.grid.\"design.mode_frequency_scale[1]\""),
            Some((2, 1))
        );
        let text = "[design]\nmode_damping = [0.7, 1.5]\n";
        assert_eq!(find_key(text, "design.mode_damping[1]"), Some((2, 1)));
    }

    #[test]
    fn dotted_keys_and_inline_tables_are_followed() {
        let field = "sweep.parameters.\"plant.arm.payload_mass\"";
        let text = "[sweep]\nparameters . \"plant.arm.payload_mass\" = { uniform = [0, 1] }\n";
        assert_eq!(find_key(text, field), Some((2, 1)));
        let text = "[sweep]\nparameters = { \"control.gain\" = { uniform = [1, 2] }, \"plant.arm.payload_mass\" = { uniform = [0, 1] } }\n";
        assert_eq!(find_key(text, field), Some((2, 55)));
        let text = "sweep = { samples = 4, parameters = { 'plant.arm.payload_mass' = { normal = [0, 1] } } }\n";
        assert_eq!(find_key(text, field), Some((1, 39)));
        assert_eq!(find_key(text, "sweep.samples"), Some((1, 11)));
        // A table set only through its sub-keys is located at the first of them.
        assert_eq!(find_key(text, "sweep.parameters"), Some((1, 24)));
        let text = "[plant]\narm.payload_mass = 0.1\n";
        assert_eq!(find_key(text, "plant.arm.payload_mass"), Some((2, 1)));
        assert_eq!(find_key(text, "plant.arm"), Some((2, 1)));
    }

    #[test]
    fn strings_and_comments_do_not_look_like_keys() {
        let text = r#"name = "[simulation] step = 1"
description = """
[simulation]
step = 2
"""
notes = '''
step = 3
'''
# [simulation]
list = [ # a comment
  1, "step = 4",
]
[simulation]
step = 5 # the one
"#;
        assert_eq!(find_key(text, "simulation.step"), Some((14, 1)));
        assert_eq!(find_key(text, "simulation"), Some((13, 1)));
        assert_eq!(find_key(text, "step"), None);
        // Escapes in quoted keys are decoded before comparing.
        assert_eq!(
            find_key("[a]\n\"b\\u002Ec\" = 1\n", "a.\"b.c\""),
            Some((2, 1))
        );
    }

    proptest::proptest! {
        #[test]
        fn any_text_is_scanned_without_a_panic(
            text in "[\\[\\]{}=\"'.,#ab \n\\\\u0é]{0,80}",
            field in "[\\[\\]\"'.ab0]{0,12}",
        ) {
            if let Some((line, col)) = find_key(&text, &field) {
                proptest::prop_assert!(line >= 1 && line <= text.lines().count().max(1));
                proptest::prop_assert!(col >= 1);
            }
        }
    }

    #[test]
    fn broken_text_gives_no_location_rather_than_a_panic() {
        for text in [
            "[sweep.parameters\n\"plant.arm",
            "a = \"unclosed\nb = 1\n",
            "= 3\n[[\n{ \n'''",
            "x = { y = [1, { z = \"é\" ",
            "\"é.ü\" = { \"",
            "a = \"\\u12",
        ] {
            let _ = find_key(text, "sweep.parameters.\"plant.arm.payload_mass\"");
            let _ = find_key(text, "x.y");
        }
        // Text that is not TOML has no key spans: the parser's own message locates its error.
        assert_eq!(find_key("a = \"unclosed\nb = 1\n", "b"), None);
        assert_eq!(find_key("[a]\nb = 1\n", "\"unclosed"), None);
    }
}

#[cfg(test)]
mod large_input_tests {
    use super::*;

    /// 90,000 levels of nesting (toml's own error comes first; the locator must not overflow
    /// the stack on the same text).
    #[test]
    fn deep_nesting_is_no_key_rather_than_a_stack_overflow() {
        let depth = 90_000;
        for (open, close) in [("[", "]"), ("{ a = ", " }")] {
            let text = format!("x = {}1{}\n", open.repeat(depth), close.repeat(depth));
            assert_eq!(key_at(&text, 1), None);
            assert_eq!(find_key(&text, "x"), None);
            let e = crate::scenario::Scenario::from_toml(&text, "deep.toml")
                .unwrap_err()
                .to_string();
            assert!(e.contains("deep.toml"), "{e}");
        }
    }

    /// The key behind an error on the last line of a file of 100,000 keys (the time bound is
    /// checked in `benches/reader.rs`).
    #[test]
    fn a_type_error_on_the_last_line_of_a_large_file_is_located() {
        let text = large_file(100_000);
        let e = crate::scenario::Scenario::from_toml(&text, "large.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 100003") && e.contains("`simulation.step`"),
            "{e}"
        );
    }
}

/// A scenario of `keys` free-form keys (in `[sweep]`, which takes any) and a type error on its
/// last line, for the tests and the benchmark of the locator.
#[doc(hidden)]
pub fn large_file(keys: usize) -> String {
    let mut text = String::from("[sweep]\n");
    for k in 0..keys {
        text.push_str(&format!("k{k} = {k}\n"));
    }
    text.push_str("[simulation]\nstep = \"fast\"\n");
    text
}
