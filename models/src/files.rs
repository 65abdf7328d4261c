//! Text helpers shared by the file readers (the plant TOML, the design JSON).

/// `text` from a file with its control characters escaped (`\n`), so that a message stays one line.
pub(crate) fn one_line(text: &str) -> String {
    text.chars().map(|c| if c.is_control() { c.escape_debug().to_string() } else { c.to_string() }).collect()
}
