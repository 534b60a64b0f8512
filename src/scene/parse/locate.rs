//! Error locations: a serde error's byte span mapped to the dotted key path it falls in, and a
//! key path mapped back to its line, through toml's span-carrying document tree.

use std::fmt::Display;
use std::ops::Range;
use std::path::Path;

use toml::de::DeValue;

use crate::scene::schema::UPDATE_RULE;
use crate::scene::SceneError;

pub(super) fn line_of(text: &str, offset: usize) -> usize {
    let offset = offset.min(text.len());
    text.as_bytes()[..offset].iter().filter(|&&b| b == b'\n').count() + 1
}

/// A TOML syntax error: toml's message without its multi-line source excerpt.
pub(super) fn syntax_error(path: &Path, text: &str, e: &toml::de::Error) -> SceneError {
    let offset = e.span().map_or(0, |s| s.start);
    let mut message = e.message().replace('\n', "; ");
    if message == "duplicate key" {
        if let Some(span) = e.span() {
            message = format!("duplicate key '{}'", &text[span]);
        }
    }
    SceneError::At { path: path.into(), line: line_of(text, offset), key: String::new(), message }
}

pub(super) struct Locator<'a> {
    pub(super) path: &'a Path,
    pub(super) text: &'a str,
    pub(super) root: DeValue<'a>,
}

impl Locator<'_> {
    /// An error about `key` (a dotted path such as `objects[1].radius`), reported on the line
    /// of the deepest part of that path present in the file (the table, for a missing key).
    pub(super) fn error(&self, key: &str, message: impl Display) -> SceneError {
        let span = self.walk(key).1;
        self.at(span.start, key, message)
    }

    pub(super) fn at(&self, offset: usize, key: &str, message: impl Display) -> SceneError {
        SceneError::At {
            path: self.path.into(),
            line: line_of(self.text, offset),
            key: key.into(),
            message: message.to_string(),
        }
    }

    /// Follows `key` as far as it exists. Returns the value reached, its span and whether the
    /// whole path was found. (Table spans are their `[header]`, root's is empty: line 1.)
    pub(super) fn walk(&self, key: &str) -> (&DeValue<'_>, Range<usize>, bool) {
        let mut node = &self.root;
        let mut span = 0..0;
        for part in key.split('.').filter(|p| !p.is_empty()) {
            let (name, index) = match part.split_once('[') {
                Some((name, rest)) => (name, rest.trim_end_matches(']').parse::<usize>().ok()),
                None => (part, None),
            };
            let Some(v) = node.get(name) else {
                return (node, span, false);
            };
            (node, span) = (v.get_ref(), v.span());
            if let Some(i) = index {
                let Some(v) = node.get(i) else {
                    return (node, span, false);
                };
                (node, span) = (v.get_ref(), v.span());
            }
        }
        (node, span, true)
    }

    /// A serde error from pass 1, rephrased and given its key path.
    pub(super) fn serde_error(&self, e: &toml::de::Error) -> SceneError {
        // An empty span is the document root's (e.g. a missing top-level table).
        let offset = e.span().filter(|s| !s.is_empty()).map(|s| s.start);
        let key = offset.and_then(|o| key_at(&self.root, o, "")).unwrap_or_default();
        self.at(offset.unwrap_or(0), &key, tidy_serde_message(e.message()))
    }
}

/// The dotted path of the innermost value whose span holds `offset`. A *key* holding it
/// yields the path of the table the key is in: that is where an unknown key belongs.
pub(super) fn key_at(value: &DeValue<'_>, offset: usize, path: &str) -> Option<String> {
    let holds = |span: Range<usize>| span.contains(&offset);
    match value {
        DeValue::Table(table) => {
            for (k, v) in table.iter() {
                let child = if path.is_empty() { k.get_ref().to_string() } else { format!("{path}.{}", k.get_ref()) };
                // Children first: a `[table]`'s span is only its header, so its keys lie outside.
                if let Some(found) = key_at(v.get_ref(), offset, &child) {
                    return Some(found);
                }
                // Key before value: a `[table]` header span holds its own key.
                if holds(k.span()) {
                    return Some(path.to_string());
                }
                if holds(v.span()) {
                    return Some(child);
                }
            }
        }
        DeValue::Array(items) => {
            for (i, v) in items.iter().enumerate() {
                let child = format!("{path}[{i}]");
                if let Some(found) = key_at(v.get_ref(), offset, &child) {
                    return Some(found);
                }
                if holds(v.span()) {
                    return Some(child);
                }
            }
        }
        _ => {}
    }
    None
}

/// serde's wording → ours: "unknown field `radus`, expected one of `shape`, `name`" becomes
/// "unknown key 'radus' (expected one of: shape, name)".
pub(super) fn tidy_serde_message(message: &str) -> String {
    let quoted: Vec<&str> = message.split('`').skip(1).step_by(2).collect();
    let listing = |what: &str| match quoted.as_slice() {
        [] => message.to_string(),
        [bad] => format!("unknown {what} '{bad}'"),
        [bad, expected @ ..] => format!("unknown {what} '{bad}' (expected one of: {})", expected.join(", ")),
    };
    if message.starts_with("unknown field") {
        listing("key")
    } else if message.starts_with("unknown variant") {
        listing("value")
    } else if let (true, [name]) = (message.starts_with("missing field"), quoted.as_slice()) {
        format!("missing key '{name}'")
    } else if message.contains("untagged enum RawScale") {
        "expected a number or an array of 3 numbers".to_string()
    } else if message.contains("untagged enum RawUpdate") {
        format!("expected {UPDATE_RULE}")
    } else {
        // Name types as a scene author knows them, not as Rust spells them.
        let mut message = message.replace('`', "'").replace('\n', "; ");
        message = message.replace("expected f32", "expected a number");
        message = message.replace("expected u32", "expected a non-negative integer");
        if let Some(i) = message.find("expected struct ") {
            message.replace_range(i.., "expected a table");
        }
        message
    }
}
