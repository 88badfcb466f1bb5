//! The sections of the report's page, from the findings about each eye.

use super::*;

/// `0.34 (6/13)`: logMAR with its Snellen fraction.
fn acuity_text(a: &acuity::Acuity) -> String {
    format!(
        "{:.2} ({})",
        a.logmar + 0.0,
        chart::layout::snellen_fraction(a.logmar)
    )
}

/// `-2.25`: diopters with two decimals and their sign.
fn d(v: f64) -> String {
    format!("{:+.2}", v + 0.0)
}

/// The page.
pub(super) fn page(all: &[EyeFindings], chart: &chart::Chart, a: &ReportArgs) -> Result<Page> {
    let names: Vec<&str> = all.iter().map(|f| f.eye.name.as_str()).collect();
    let mut page = Page::new(&format!("Vision report: {}", names.join(" and ")));
    page.note(&format!(
        "Made by vsi {} from the eyes' measured wavefronts. Pictures are simulations of what the eye sees, not photographs; the methods and their limits are in the repository's docs (docs/optics.md, docs/rendering.md, docs/night.md).",
        env!("CARGO_PKG_VERSION")
    ));

    page.heading(2, "Summary");
    let mut header = vec!["".to_string()];
    header.extend(names.iter().map(|n| n.to_string()));
    let row = |label: &str, f: &dyn Fn(&EyeFindings) -> String| {
        let mut r = vec![label.to_string()];
        r.extend(all.iter().map(f));
        r
    };
    let rows = vec![
        row("Source", &|f| f.eye.source.clone().unwrap_or_default()),
        row("Measured pupil (mm)", &|f| {
            format!("{}", f.eye.wavefront.pupil_diameter_mm())
        }),
        row("Measured at (nm)", &|f| {
            format!("{}", f.eye.wavefront.wavelength_nm())
        }),
        row("Pupil of this report (mm)", &|f| format!("{}", f.pupil_mm)),
        row("Predicted acuity, uncorrected (logMAR)", &|f| {
            acuity_text(&f.acuity_uncorrected)
        }),
        row("Predicted acuity, best-corrected (logMAR)", &|f| {
            acuity_text(&f.acuity_corrected)
        }),
        row("RMS, all orders (um)", &|f| {
            let r: f64 = f.rms_by_order.iter().map(|(_, v)| v * v).sum();
            format!("{:.3}", r.sqrt())
        }),
        row("RMS, higher orders (um)", &|f| {
            let r: f64 = f
                .rms_by_order
                .iter()
                .filter(|(n, _)| *n >= 3)
                .map(|(_, v)| v * v)
                .sum();
            format!("{:.3}", r.sqrt())
        }),
    ];
    let header_refs: Vec<&str> = header.iter().map(String::as_str).collect();
    page.table(&header_refs, &rows);

    page.heading(2, "Wavefront, point spread and contrast transfer");
    page.note("Left: the point spread function, the image of a distant point of light as the retina receives it. Middle: the wavefront error over the pupil as the examiner faces the eye. Right: the modulation transfer (how much contrast survives at each spatial frequency) against the aberration-free eye's.");
    for f in all {
        page.pictures(&[Picture {
            png: f.psf_png.clone(),
            caption: format!("{} at {} mm", f.eye.name, f.pupil_mm),
            width_px: Some(PSF_SHOWN_WIDTH_PX),
        }]);
    }

    page.heading(2, "RMS wavefront error by radial order (um)");
    page.note("Over the report's pupil, at the measurement wavelength (the wavefront's own coefficients; the chromatic eye's focus shift at other wavelengths is not included).");
    let max_n = all
        .iter()
        .flat_map(|f| f.rms_by_order.iter().map(|(n, _)| *n))
        .max()
        .unwrap_or(2);
    let rows: Vec<Vec<String>> = (2..=max_n)
        .map(|n| {
            let label = match n {
                2 => "2 (defocus, astigmatism)".to_string(),
                3 => "3 (coma, trefoil)".to_string(),
                4 => "4 (spherical aberration, ...)".to_string(),
                n => n.to_string(),
            };
            row(&label, &|f| {
                f.rms_by_order
                    .iter()
                    .find(|(m, _)| *m == n)
                    .map_or("-".into(), |(_, v)| format!("{v:.3}"))
            })
        })
        .collect();
    page.table(&header_refs, &rows);

    page.heading(2, "Objective refraction");
    page.note(&format!(
        "The sphero-cylindrical correction (minus cylinder, at the cornea: a contact-lens power; spectacles at 12 mm differ by F/(1 - 0.012 F), a few hundredths of a diopter below 3 D) that each method finds over the report's pupil, refracted at {FIGURE_WAVELENGTH_NM} nm: minimum RMS (the second-order Zernike terms), paraxial (the wavefront's curvature at the pupil centre, to which the rotationally symmetric and astigmatic terms of every radial order contribute), and the lens that maximises the visual Strehl ratio in the frequency domain (VSOTF), in the spatial domain (VSX), or the neural sharpness (NS), after Thibos, Hong, Bradley & Applegate (J Vis 2004). Methods agree for an eye without higher-order aberrations; where they differ, the metric methods are nearer a subjective refraction. The best-corrected pictures below use the VSOTF lens."
    ));
    for f in all {
        if all.len() > 1 {
            page.heading(3, &f.eye.name);
        }
        let rows: Vec<Vec<String>> = f
            .refractions
            .iter()
            .map(|r| {
                vec![
                    r.method.name().to_string(),
                    d(r.rx.sphere_d),
                    d(r.rx.cylinder_d),
                    format!("{:.0}", r.rx.axis_deg),
                    d(r.power.m_d),
                    r.metric.map_or("-".into(), |v| format!("{v:.3}")),
                ]
            })
            .collect();
        page.table(
            &[
                "method",
                "sphere (D)",
                "cylinder (D)",
                "axis (deg)",
                "M (D)",
                "metric at its best",
            ],
            &rows,
        );
    }

    page.heading(2, "Predicted acuity");
    for f in all {
        page.key_figure(&format!(
            "{}: predicted logMAR {} uncorrected, {} best-corrected",
            f.eye.name,
            acuity_text(&f.acuity_uncorrected),
            acuity_text(&f.acuity_corrected)
        ));
    }
    page.note(&format!(
        "Letter acuity on the ETDRS letters at {} m predicted by a computational observer (docs/acuity.md): Sloan letters imaged through the eye's optics at {} nm, a neural filter and noise, read by an ideal template matcher; threshold at {:.0} % correct. Its one constant is calibrated to logMAR -0.10 for a normal eye's higher-order aberrations at 4 mm. The curve is the best-corrected eye with extra defocus: negative values are objects nearer than the chart (a presbyope reading), for an eye that cannot accommodate further.",
        a.distance_m,
        acuity::DEFAULT_WAVELENGTH_NM,
        100.0 * acuity::DEFAULT_CRITERION,
    ));
    page.pictures(
        &all.iter()
            .map(|f| Picture {
                png: f.acuity_curve_png.clone(),
                caption: format!("{}: predicted acuity through focus", f.eye.name),
                width_px: Some(SHOWN_WIDTH_PX),
            })
            .collect::<Vec<_>>(),
    );

    page.heading(2, "The eye chart");
    page.note(&format!(
        "An ETDRS chart at {} m ({} to {} logMAR; {} x {} px at {} arcmin per pixel), in colour, each eye fixating the chart and accommodating what its age allows ({}).",
        a.distance_m,
        "1.0",
        "-0.1",
        chart.width(),
        chart.height(),
        CHART_ARCMIN_PER_PX,
        match a.age {
            Some(y) => format!("age {y}"),
            None => format!(
                "age not given: {} assumed",
                render::simulator::options::DEFAULT_AGE_YEARS
            ),
        }
    ));
    let sharp = render::LinearImage::new(
        chart.width(),
        chart.height(),
        chart.arcmin_per_px(),
        [0, 1, 2].map(|_| chart.luminance().to_vec()),
    )?;
    let pics = vec![Picture {
        png: png(&sharp, DisplayMap::default())?,
        caption: "The chart as printed".into(),
        width_px: Some(SHOWN_WIDTH_PX),
    }];
    page.pictures(&pics);
    for f in all {
        page.pictures(&[
            Picture {
                png: f.chart_png.clone(),
                caption: format!(
                    "As {} sees it uncorrected ({} mm pupil)",
                    f.eye.name, f.pupil_mm
                ),
                width_px: Some(SHOWN_WIDTH_PX),
            },
            Picture {
                png: f.corrected_chart_png.clone(),
                caption: format!("{}, best-corrected ({})", f.eye.name, f.correction_text),
                width_px: Some(SHOWN_WIDTH_PX),
            },
        ]);
    }

    page.heading(2, "By day and by night");
    page.note(&format!(
        "The same street by day (white at {DAY_WHITE_CD_M2} cd/m2) and at night (lamps and headlights of 10^4 to 10^5 cd/m2 on a dark road, shown through a filmic tone map at +{NIGHT_EXPOSURE_EV} EV). The pupil is the one the light sets (Watson & Yellott 2012; at night, that of the lit road at {NIGHT_ADAPTING_CD_M2} cd/m2), at most the measured pupil; the eye's straylight is included where it is known. The eye wears its best sphero-cylindrical correction (the VSOTF lens), so what remains is what glasses cannot fix."
    ));
    for f in all {
        page.pictures(&[
            Picture {
                png: f.day_png.clone(),
                caption: format!("{} by day, {:.1} mm pupil", f.eye.name, f.day_pupil_mm),
                width_px: Some(SHOWN_WIDTH_PX),
            },
            Picture {
                png: f.night_png.clone(),
                caption: format!("{} at night, {:.1} mm pupil", f.eye.name, f.night_pupil_mm),
                width_px: Some(SHOWN_WIDTH_PX),
            },
        ]);
    }
    Ok(page)
}
