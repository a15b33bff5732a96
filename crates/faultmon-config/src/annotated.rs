//! The commented config file read line by line: which line sets which key, commented out or not.
//!
//! `config/faultmon.toml` documents every key in place, some of them commented out (a whole
//! section, like `# [imu]`, or one key, like `# iceoryx2_config = …`). The key table's test
//! writes the facts line above each of those lines, and `faultmon install-unit` sets the values a
//! robot's copy differs in through [`set`], by key, never by matching the prose around them.

use crate::keys::{self, Key};

/// A line that sets a key.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeyLine {
    /// Its index in the text's lines.
    pub line: usize,
    /// The key.
    pub key: &'static Key,
    /// Inside a section that is commented out as a whole (its lines start with `# `, its prose
    /// with `# # `).
    pub in_commented_section: bool,
}

/// The section a line opens, and whether it is commented out: `[a.b]`, `# [a.b]`,
/// `[[a.b]]`, `# [[a.b]]`.
fn header(line: &str) -> Option<(&str, bool)> {
    let (rest, commented) = match line.strip_prefix("# ") {
        Some(r) => (r, true),
        None => (line, false),
    };
    let inner = rest
        .strip_prefix("[[")
        .and_then(|r| r.strip_suffix("]]"))
        .or_else(|| rest.strip_prefix('[').and_then(|r| r.strip_suffix(']')))?;
    inner
        .chars()
        .all(|c| c.is_ascii_lowercase() || c == '_' || c == '.')
        .then_some((inner, commented))
}

/// The bare key a line sets (`name = …` or `# name = …`).
fn assignment(line: &str) -> Option<&str> {
    let rest = line.strip_prefix("# ").unwrap_or(line);
    let (name, _) = rest.split_once(" = ")?;
    name.chars()
        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_')
        .then_some(name)
}

/// Every line of `text` that sets a key of the table, in order. A section header that is itself
/// a key (`[[robot.wheels]]`, `[ros.joints]`) counts as the line that sets it; the lines inside
/// such a section are its value. A commented line naming no key is prose.
pub fn key_lines(text: &str) -> Vec<KeyLine> {
    let mut out = Vec::new();
    let mut section = String::new();
    let mut section_commented = false;
    for (i, line) in text.lines().enumerate() {
        if let Some((s, commented)) = header(line) {
            if let Some(key) = keys::find(s) {
                out.push(KeyLine {
                    line: i,
                    key,
                    in_commented_section: false,
                });
            }
            // A table that is itself a key ([[robot.wheels]], [ros.joints]): its lines are
            // its value, not keys of the section before it.
            section = s.to_string();
            section_commented = commented;
            continue;
        }
        if keys::find(&section).is_some() {
            continue;
        }
        if let Some(name) = assignment(line) {
            if let Some(key) = keys::find(&format!("{section}.{name}")) {
                out.push(KeyLine {
                    line: i,
                    key,
                    in_commented_section: section_commented,
                });
            }
        }
    }
    out
}

/// Why [`set`] could not set a key.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SetError {
    /// No line of the text sets the key (or only inside a section that is commented out as a
    /// whole, which one line cannot bring in).
    #[error("{0}: no line sets it in an uncommented section")]
    NoLine(&'static str),
    /// Not a key of the table.
    #[error("{0}: not a config key")]
    Unknown(String),
}

/// `text` with the line that sets `name` set to `literal` (a TOML value), uncommented if it was
/// commented out; the prose around it unchanged.
pub fn set(text: &str, name: &str, literal: &str) -> Result<String, SetError> {
    let key = keys::find(name).ok_or_else(|| SetError::Unknown(name.to_string()))?;
    let at = key_lines(text)
        .into_iter()
        .find(|l| l.key.name == key.name && !l.in_commented_section)
        .ok_or(SetError::NoLine(key.name))?;
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    lines[at.line] = format!("{} = {literal}", key.leaf());
    let mut out = lines.join("\n");
    if text.ends_with('\n') {
        out.push('\n');
    }
    Ok(out)
}
