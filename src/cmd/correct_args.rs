//! `--correct`, `--rx`, `--vertex-mm`, `--add`: how each eye of a rendering command is
//! corrected, parsed and checked before any file is read, and the correction applied in the
//! words of the sidecars and summary lines.

use anyhow::{anyhow, bail, Result};
use clap::Args;
use optics::correction::{Correction, CorrectionError, Lens, SPECTACLE_VERTEX_MM};
use optics::refraction::SpheroCylinder;
use render::AppliedCorrection;

/// The correction flags (part of every rendering command's optics options).
#[derive(Debug, Clone, Args)]
pub struct CorrectArgs {
    /// Correct the eye: none; sphcyl, its own best sphero-cylinder removed at 555 nm over the
    /// pupil used (the higher-order aberrations stay: keratoconic ghosting, monocular
    /// diplopia); rx, the lenses of --rx worn at --vertex-mm [default: none]. Applied before
    /// --fixate-m's accommodation rule. With --compare, "A,B" gives each eye its own.
    #[arg(long, value_name = "HOW", requires = "eye")]
    pub correct: Option<String>,
    /// The prescription worn with --correct rx: "S C x A" in diopters and degrees, e.g.
    /// "-2.00 -1.00 x 30", "-2 -1 x30", "-2/-1x30", "pl -1 x 90", or a sphere alone ("-2");
    /// either cylinder sign. With --compare, "A,B" gives each eye its own.
    #[arg(
        long,
        value_name = "S C x A",
        allow_hyphen_values = true,
        requires = "eye"
    )]
    pub rx: Option<String>,
    /// Distance of the --rx lens in front of the cornea in mm, 0 to 25: 12 for spectacles, 0
    /// for contact lenses; each principal meridian acts at the cornea as F / (1 - d F)
    /// [default: 12]. With --compare, "A,B".
    #[arg(long, value_name = "MM", allow_hyphen_values = true, requires = "eye")]
    pub vertex_mm: Option<String>,
    /// Reading addition in diopters (0 to 4), added to the sphere of --rx at the lens plane.
    /// With --compare, "A,B".
    #[arg(long, value_name = "D", allow_hyphen_values = true, requires = "eye")]
    pub add: Option<String>,
}

/// How one eye is to be corrected, as typed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum How {
    None,
    SphCyl,
    Rx,
}

/// `"A"` or `"A,B"` as one text per side (one text serves every side).
fn texts<'a>(flag: &str, text: &'a str, sides: usize) -> Result<Vec<&'a str>> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    match parts.len() {
        1 => Ok(vec![parts[0]; sides]),
        n if n == sides => Ok(parts),
        n if sides == 1 => bail!("{flag} takes one value here, got {n} ({text:?})"),
        n => bail!("{flag} takes one value or one per eye ({sides}), got {n} ({text:?})"),
    }
}

/// A power in diopters: a number, or `pl` / `plano` for zero.
fn power(flag: &str, whole: &str, part: &str, what: &str) -> Result<f64> {
    if part.eq_ignore_ascii_case("pl") || part.eq_ignore_ascii_case("plano") {
        return Ok(0.0);
    }
    part.parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
        .ok_or_else(|| anyhow!("{flag} {whole:?}: the {what} {part:?} is not a number"))
}

/// `"S C x A"`, `"S C xA"`, `"S/CxA"` or `"S"` (with `pl` for a plano sphere or cylinder).
pub fn parse_rx(text: &str) -> Result<SpheroCylinder> {
    let flag = "--rx";
    let spaced = text
        .to_ascii_lowercase()
        .replace('\u{d7}', " x ")
        .replace('/', " ")
        .replace('x', " x ");
    let tokens: Vec<&str> = spaced.split_whitespace().collect();
    let shape = "give \"S C x A\", e.g. \"-2.00 -1.00 x 30\", or a sphere alone";
    match tokens.as_slice() {
        [s] => Ok(SpheroCylinder {
            sphere_d: power(flag, text, s, "sphere")?,
            cylinder_d: 0.0,
            axis_deg: 0.0,
        }),
        [s, c, "x", a] => Ok(SpheroCylinder {
            sphere_d: power(flag, text, s, "sphere")?,
            cylinder_d: power(flag, text, c, "cylinder")?,
            axis_deg: a
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| anyhow!("{flag} {text:?}: the axis {a:?} is not a number"))?,
        }),
        [] => bail!("{flag} is empty: {shape}"),
        _ => bail!("{flag} {text:?}: {shape}"),
    }
}

/// A lens refused, in the words of the flag that set the value.
fn lens_error(e: CorrectionError, rx: &str) -> anyhow::Error {
    match &e {
        CorrectionError::OutOfRange { field, .. } => {
            let flag = match *field {
                "vertex_mm" => "--vertex-mm".to_string(),
                "add_D" => "--add".to_string(),
                "sphere_D" => format!("--rx {rx:?} (sphere)"),
                "cylinder_D" => format!("--rx {rx:?} (cylinder)"),
                "axis_deg" => format!("--rx {rx:?} (axis)"),
                _ => format!("--rx {rx:?}"),
            };
            anyhow!("{flag}: {e}")
        }
        CorrectionError::Wavefront(_) => anyhow!("--rx {rx:?}: {e}"),
        // Only sphcyl refracts, and it takes no lens.
        CorrectionError::Refraction(_) => anyhow!("--correct sphcyl: {e}"),
    }
}

/// `"A"` or `"A,B"` of numbers.
fn numbers(flag: &str, text: &Option<String>, sides: usize) -> Result<Vec<Option<f64>>> {
    let Some(text) = text else {
        return Ok(vec![None; sides]);
    };
    texts(flag, text, sides)?
        .into_iter()
        .map(|v| {
            v.parse::<f64>()
                .map(Some)
                .map_err(|_| anyhow!("{flag} {text:?}: {v:?} is not a number"))
        })
        .collect()
}

impl CorrectArgs {
    /// Each of `sides` eyes' correction, every flag checked and every combination that makes
    /// no sense refused (a prescription without `--correct rx`, `--correct rx` without one).
    pub fn corrections(&self, sides: usize) -> Result<Vec<Correction>> {
        let how: Vec<How> = match &self.correct {
            None => vec![How::None; sides],
            Some(text) => texts("--correct", text, sides)?
                .into_iter()
                .map(|v| match v.to_ascii_lowercase().as_str() {
                    "none" => Ok(How::None),
                    "sphcyl" => Ok(How::SphCyl),
                    "rx" => Ok(How::Rx),
                    _ => Err(anyhow!(
                        "--correct {text:?}: {v:?} is not none, sphcyl or rx"
                    )),
                })
                .collect::<Result<_>>()?,
        };
        let wears = how.contains(&How::Rx);
        for (given, flag) in [
            (self.rx.is_some(), "--rx"),
            (self.vertex_mm.is_some(), "--vertex-mm"),
            (self.add.is_some(), "--add"),
        ] {
            if given && !wears {
                bail!("{flag} describes the lenses of --correct rx: give --correct rx (or drop {flag})");
            }
        }
        let rx: Vec<Option<&str>> = match &self.rx {
            None => vec![None; sides],
            Some(text) => texts("--rx", text, sides)?.into_iter().map(Some).collect(),
        };
        let vertex = numbers("--vertex-mm", &self.vertex_mm, sides)?;
        let add = numbers("--add", &self.add, sides)?;
        (0..sides)
            .map(|i| match how[i] {
                How::None => Ok(Correction::None),
                How::SphCyl => Ok(Correction::SphCyl),
                How::Rx => {
                    let text = rx[i].ok_or_else(|| {
                        anyhow!("--correct rx needs the prescription: give --rx \"S C x A\", e.g. --rx \"-2.00 -1.00 x 30\"")
                    })?;
                    let lens = Lens::new(
                        parse_rx(text)?,
                        vertex[i].unwrap_or(SPECTACLE_VERTEX_MM),
                        add[i].unwrap_or(0.0),
                    )
                    .map_err(|e| lens_error(e, text))?;
                    Ok(Correction::Lens(lens))
                }
            })
            .collect()
    }
}

/// `-3.12 -1.40 x 12` (two decimals, the axis whole).
pub fn rx_text(rx: SpheroCylinder) -> String {
    // + 0.0 turns a negative zero into a zero.
    format!(
        "{:+.2} {:+.2} x {:.0}",
        rx.sphere_d + 0.0,
        rx.cylinder_d + 0.0,
        rx.axis_deg
    )
}

/// `corrected: sphcyl -3.12 -1.40 x 12 at the cornea` for a summary line, `None` uncorrected.
pub fn summary(c: &AppliedCorrection) -> Option<String> {
    match c.correction {
        Correction::None => None,
        Correction::SphCyl => Some(format!("corrected: sphcyl {}", rx_text(c.at_cornea))),
        Correction::Lens(lens) => {
            let add = if lens.add_d() > 0.0 {
                format!(" add {:+.2}", lens.add_d())
            } else {
                String::new()
            };
            Some(format!(
                "corrected: rx {}{add} at {} mm ({} at the cornea)",
                rx_text(lens.rx()),
                lens.vertex_mm(),
                rx_text(c.at_cornea)
            ))
        }
    }
}

/// The correction for a sidecar: the method, the power at the cornea, and for lenses the
/// prescription, vertex and addition.
pub fn json(c: &AppliedCorrection) -> serde_json::Value {
    let s = |rx: SpheroCylinder| {
        serde_json::json!({
            "sphere_D": rx.sphere_d + 0.0,
            "cylinder_D": rx.cylinder_d + 0.0,
            "axis_deg": rx.axis_deg + 0.0,
        })
    };
    let mut v = serde_json::json!({
        "method": c.correction.name(),
        "at_cornea": s(c.at_cornea),
        "refracted_at_nm": c.refracted_at_nm,
    });
    if let Correction::Lens(lens) = c.correction {
        v["rx"] = s(lens.rx());
        v["vertex_mm"] = lens.vertex_mm().into();
        v["add_D"] = lens.add_d().into();
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prescriptions_are_read_in_their_usual_spellings() {
        let want = (-2.0, -1.0, 30.0);
        for text in [
            "-2.00 -1.00 x 30",
            "-2 -1 x30",
            "-2/-1x30",
            "-2 -1 X 30",
            "-2.00 -1.00 \u{d7} 30",
        ] {
            let r = parse_rx(text).unwrap();
            assert_eq!((r.sphere_d, r.cylinder_d, r.axis_deg), want, "{text}");
        }
        let r = parse_rx("pl -1.5 x 90").unwrap();
        assert_eq!((r.sphere_d, r.cylinder_d, r.axis_deg), (0.0, -1.5, 90.0));
        assert_eq!(parse_rx("+1.25").unwrap().sphere_d, 1.25);
        assert_eq!(parse_rx("plano").unwrap().sphere_d, 0.0);
        for bad in [
            "",
            "-2 -1",
            "-2 -1 x",
            "abc",
            "-2 -1 x 30 x 4",
            "-2 one x 30",
        ] {
            assert!(parse_rx(bad).is_err(), "{bad}");
        }
    }
}
