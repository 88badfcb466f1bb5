//! Shack-Hartmann slope files (CSV) and the small CSV tokenizer the eye readers share.

/// The non-empty, non-comment lines of a CSV text as `(1-based line number, trimmed cells)`.
/// Lines starting with `#` are comments.
pub(crate) fn csv_rows(text: &str) -> impl Iterator<Item = (usize, Vec<String>)> + '_ {
    text.lines().enumerate().filter_map(|(i, raw)| {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            None
        } else {
            Some((
                i + 1,
                line.split(',').map(|c| c.trim().to_string()).collect(),
            ))
        }
    })
}
