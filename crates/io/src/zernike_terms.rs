//! Coefficients as eye files give them (an index in some ordering, or a mode) gathered into
//! one ANSI coefficient list, refusing indices out of range and terms given twice.

use optics::limits::{show, MAX_COEFFICIENT_UM};
use optics::ordering::{index_to_ansi, native_mode, AnsiTerm};
use optics::zernike::{term_count, Mode, Ordering};

/// Units of the coefficients in a file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Units {
    /// Micrometres (vsi's own unit).
    Micrometres,
    /// Waves at the file's wavelength.
    Waves,
}

/// Nanometres in a micrometre.
const NM_PER_UM: f64 = 1000.0;

impl Units {
    /// The unit named `text` (`um`, `micrometres`, `microns`, `waves`), case-insensitive.
    pub fn parse(text: &str) -> Option<Units> {
        match text.trim().to_ascii_lowercase().as_str() {
            "um" | "µm" | "micrometres" | "micrometers" | "microns" => Some(Units::Micrometres),
            "waves" | "wave" | "lambda" => Some(Units::Waves),
            _ => None,
        }
    }

    /// `value` in these units as micrometres at `wavelength_nm`.
    pub fn to_um(self, value: f64, wavelength_nm: f64) -> f64 {
        match self {
            Units::Micrometres => value,
            Units::Waves => value * wavelength_nm / NM_PER_UM,
        }
    }
}

impl std::fmt::Display for Units {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Units::Micrometres => "um",
            Units::Waves => "waves",
        })
    }
}

/// The ordering named `text` (`ansi`/`osa`, `noll`, `fringe`/`arizona`, `malacara`).
pub fn parse_ordering(text: &str) -> Option<Ordering> {
    match text.trim().to_ascii_lowercase().as_str() {
        "ansi" | "osa" | "iso" => Some(Ordering::Ansi),
        "noll" => Some(Ordering::Noll),
        "fringe" | "arizona" => Some(Ordering::Fringe),
        "malacara" => Some(Ordering::Malacara),
        _ => None,
    }
}

/// One ANSI term read from a file.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Term {
    /// The ANSI mode.
    pub mode: Mode,
    /// ANSI unit-RMS coefficient in um.
    pub value_um: f64,
    /// Where it was read (`line 4`, `zernike_um.12`), quoted when it is repeated.
    pub place: String,
    /// What the file called it (`index j = 5 (Z(2, 0))`).
    pub what: String,
}

/// First index of `ordering` (ANSI counts from piston = 0, the others from 1).
pub(crate) fn first_index(ordering: Ordering) -> usize {
    match ordering {
        Ordering::Ansi => 0,
        _ => 1,
    }
}

/// The last index of `ordering` that stays within `max_order`.
fn last_index(ordering: Ordering, max_order: u32) -> usize {
    match ordering {
        Ordering::Fringe => (1..=FRINGE_SET)
            .rev()
            .find(|&j| native_mode(j, ordering).is_ok_and(|m| m.n <= max_order))
            .unwrap_or(1),
        _ => term_count(max_order) - 1 + first_index(ordering),
    }
}

/// Size of the standard Fringe set.
const FRINGE_SET: usize = 37;

/// The native mode and ANSI term of index `j` in `ordering`, or the problem with `j`.
pub(crate) fn index_term(
    j: usize,
    ordering: Ordering,
    max_order: u32,
) -> Result<(Mode, AnsiTerm), String> {
    let range = || {
        format!(
            "index j = {j} is out of range for {ordering} ordering ({} to {}, radial order <= {max_order})",
            first_index(ordering),
            last_index(ordering, max_order)
        )
    };
    let native = native_mode(j, ordering).map_err(|_| range())?;
    let term = index_to_ansi(j, ordering).map_err(|_| range())?;
    if term.mode.n > max_order {
        return Err(range());
    }
    Ok((native, term))
}

/// ANSI coefficients (um, from j = 0) from `terms`; on a repeated mode, the index of the
/// offending term and the problem.
pub(crate) fn collect(terms: &[Term]) -> Result<Vec<f64>, (usize, String)> {
    let mut out: Vec<Option<usize>> = Vec::new();
    for (k, t) in terms.iter().enumerate() {
        // Checked per term, so that the message names the cell the user typed.
        if t.value_um.is_nan() || t.value_um.abs() > MAX_COEFFICIENT_UM {
            return Err((
                k,
                format!(
                    "{} is {} um, more than the {MAX_COEFFICIENT_UM} um an eye may have",
                    t.what,
                    show(t.value_um)
                ),
            ));
        }
        let j = t.mode.ansi();
        if out.len() <= j {
            out.resize(j + 1, None);
        }
        if let Some(earlier) = out[j] {
            let e = &terms[earlier];
            return Err((k, format!("{} repeats `{}` ({})", t.what, e.place, e.what)));
        }
        out[j] = Some(k);
    }
    Ok(out
        .into_iter()
        .map(|k| k.map_or(0.0, |k| terms[k].value_um))
        .collect())
}

/// ANSI coefficients (um, from j = 0) of `coefficients_um` listed in `ordering` from its first
/// index (ANSI from piston, the others from 1), scaled to unit-RMS ANSI terms and checked as a
/// table's would be (each index a mode of radial order at most `max_order`, each value at
/// most [`MAX_COEFFICIENT_UM`]); the problem in words otherwise.
pub fn ansi_from_ordered(
    coefficients_um: &[f64],
    ordering: Ordering,
    max_order: u32,
) -> Result<Vec<f64>, String> {
    let first = first_index(ordering);
    let terms: Vec<Term> = coefficients_um
        .iter()
        .enumerate()
        .map(|(k, &c)| {
            let j = first + k;
            let (_, term) = index_term(j, ordering, max_order)?;
            Ok(Term {
                mode: term.mode,
                value_um: c * term.scale,
                place: format!("coefficient {k}"),
                what: format!("coefficient {k} (index j = {j} in {ordering} ordering)"),
            })
        })
        .collect::<Result<_, String>>()?;
    if let Some(k) = coefficients_um.iter().position(|c| !c.is_finite()) {
        return Err(format!(
            "coefficient {k} is {}: coefficients must be finite",
            coefficients_um[k]
        ));
    }
    collect(&terms).map_err(|(_, why)| why)
}
