//! CSV eye files: two columns `j,c_um`, the pupil and wavelength given by the caller.

use std::path::Path;

use optics::{Eye, Wavefront};

use super::{default_name, to_ansi, CsvEyeParams, EyeFileError};

/// A two-column CSV eye file `j,c_um` (coefficients in um, `j` in `params.ordering`), with an
/// optional `j,c_um` header and `#` comment lines.
pub fn read_eye_csv(path: &Path, params: CsvEyeParams) -> Result<Eye, EyeFileError> {
    let text = std::fs::read_to_string(path).map_err(|source| EyeFileError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    parse_eye_csv(crate::slopes::strip_bom(&text), path, params)
}

/// [`read_eye_csv`] on text already read.
pub fn parse_eye_csv(text: &str, path: &Path, params: CsvEyeParams) -> Result<Eye, EyeFileError> {
    let csv_err = |line: usize, column: &str, problem: String| EyeFileError::Csv {
        path: path.to_path_buf(),
        line,
        column: column.to_string(),
        problem,
    };
    let mut pairs = Vec::new();
    for (row, (line, cells)) in crate::slopes::csv_rows(text).enumerate() {
        if row == 0 && cells.iter().any(|c| c.parse::<f64>().is_err()) {
            // A header: it must name exactly the two columns.
            let names: Vec<String> = cells.iter().map(|c| c.to_ascii_lowercase()).collect();
            if names != ["j", "c_um"] {
                return Err(csv_err(
                    line,
                    "header",
                    format!("expected columns `j,c_um`, got `{}`", cells.join(",")),
                ));
            }
            continue;
        }
        if cells.len() != 2 {
            return Err(csv_err(
                line,
                "j,c_um",
                format!(
                    "expected 2 columns, got {} (`{}`)",
                    cells.len(),
                    cells.join(",")
                ),
            ));
        }
        let j: usize = cells[0].parse().map_err(|_| {
            csv_err(
                line,
                "j",
                format!("{:?} is not a whole-number index", cells[0]),
            )
        })?;
        let c: f64 = cells[1]
            .parse()
            .ok()
            .filter(|c: &f64| c.is_finite())
            .ok_or_else(|| {
                csv_err(
                    line,
                    "c_um",
                    format!("{:?} is not a finite number", cells[1]),
                )
            })?;
        pairs.push((j, c, format!("line {line}")));
    }
    if pairs.is_empty() {
        return Err(EyeFileError::EmptyCsv {
            path: path.to_path_buf(),
        });
    }
    let coefficients = to_ansi(pairs, params.ordering, |field, problem| {
        let line = field.trim_start_matches("line ").parse().unwrap_or(0);
        csv_err(line, "j", problem)
    })?;
    let wavefront = Wavefront::new(coefficients, params.pupil_diameter_mm, params.wavelength_nm)
        .map_err(|e| EyeFileError::Field {
            path: path.to_path_buf(),
            field: "pupil/wavelength".into(),
            problem: e.to_string(),
        })?;
    Ok(Eye {
        name: default_name(path),
        source: Some(path.display().to_string()),
        side: None,
        wavefront,
    })
}
