//! "Did you mean" suggestions for misspelt names (presets, eye-file fields).

/// The candidate closest to `name`: those sharing its first three letters first, then by
/// edit distance (so `pupil_mm` suggests `pupil_diameter_mm`, not the shorter `zernike_um`).
pub(crate) fn nearest(name: &str, candidates: &[&'static str]) -> &'static str {
    let lower = name.to_lowercase();
    let prefix: String = lower.chars().take(3).collect();
    candidates
        .iter()
        .copied()
        .min_by_key(|c| (!c.starts_with(&prefix), levenshtein(&lower, c)))
        .expect("candidates are not empty")
}

fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (k, &cb) in b.iter().enumerate() {
            let here = row[k + 1];
            row[k + 1] = (prev + usize::from(ca != cb)).min(row[k] + 1).min(here + 1);
            prev = here;
        }
    }
    row[b.len()]
}
