//! Plots (SVG): a Fig. 15-style trace of one run and tendency curves of a sweep.

use calibration_map::Element;
use firmware::Phase;
use plotters::prelude::*;

use crate::mil::Sample;

const COLORS: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
];

fn phase_color(p: Phase) -> Option<RGBColor> {
    match p {
        Phase::Fill => Some(RGBColor(255, 237, 160)),
        Phase::Torque => Some(RGBColor(254, 196, 79)),
        Phase::Speed => Some(RGBColor(161, 217, 155)),
        Phase::ShiftEnd => Some(RGBColor(158, 202, 225)),
        Phase::RapidRamp => Some(RGBColor(218, 218, 235)),
        Phase::Idle => None,
    }
}

/// Contiguous phase bands (start, end, phase).
fn bands(samples: &[Sample]) -> Vec<(f64, f64, Phase)> {
    let mut out: Vec<(f64, f64, Phase)> = Vec::new();
    for s in samples {
        match out.last_mut() {
            Some(last) if last.2 == s.phase => last.1 = s.t_s,
            _ => out.push((s.t_s, s.t_s, s.phase)),
        }
    }
    out.retain(|b| b.2 != Phase::Idle);
    out
}

fn err<E: std::fmt::Display>(e: E) -> String {
    format!("plot: {e}")
}

fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !lo.is_finite() || !hi.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    (lo - pad, hi + pad)
}

/// Engine, turbine and output speed; pressures commanded and in the chambers; element torques;
/// vehicle acceleration — with the shift phases as coloured bands.
pub fn fig15(samples: &[Sample], title: &str) -> Result<String, String> {
    let first = samples.first().ok_or("plot: empty run")?;
    let last = samples.last().ok_or("plot: empty run")?;
    // Show the shifts and a little around them, or the whole run if there are none.
    let active: Vec<&Sample> = samples.iter().filter(|s| s.phase != Phase::Idle).collect();
    let (t0, t1) = match (active.first(), active.last()) {
        (Some(a), Some(b)) if last.t_s - first.t_s < 20.0 => {
            ((a.t_s - 0.3).max(first.t_s), (b.t_s + 0.6).min(last.t_s))
        }
        _ => (first.t_s, last.t_s),
    };
    let view: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.t_s >= t0 && s.t_s <= t1)
        .collect();
    let bands = bands(samples);
    let used: Vec<Element> = Element::ALL
        .into_iter()
        .filter(|e| {
            view.iter()
                .any(|s| s.cmd_bar[e.index()] > 0.0 || s.torque_nm[e.index()] > 0.0)
        })
        .collect();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1100, 1300)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, ("sans-serif", 22)).map_err(err)?;
        let panels = root.split_evenly((4, 1));
        let draw_bands = |chart: &mut ChartContext<
            '_,
            SVGBackend<'_>,
            Cartesian2d<
                plotters::coord::types::RangedCoordf64,
                plotters::coord::types::RangedCoordf64,
            >,
        >,
                          y0: f64,
                          y1: f64|
         -> Result<(), String> {
            for (a, b, p) in &bands {
                if let Some(c) = phase_color(*p) {
                    if *b >= t0 && *a <= t1 {
                        chart
                            .draw_series(std::iter::once(Rectangle::new(
                                [(a.max(t0), y0), (b.min(t1), y1)],
                                c.mix(0.6).filled(),
                            )))
                            .map_err(err)?;
                    }
                }
            }
            Ok(())
        };
        type Series<'a> = (&'a str, RGBColor, Box<dyn Fn(&Sample) -> f64 + 'a>, bool);
        let panel = |area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
                     ylabel: &str,
                     series: Vec<Series<'_>>|
         -> Result<(), String> {
            let (y0, y1) = range(
                series
                    .iter()
                    .flat_map(|(_, _, f, _)| view.iter().map(|s| f(s))),
            );
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d(t0..t1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc("time (s)")
                .y_desc(ylabel)
                .light_line_style(WHITE)
                .draw()
                .map_err(err)?;
            draw_bands(&mut chart, y0, y1)?;
            for (name, color, f, dashed) in series {
                let pts: Vec<(f64, f64)> = view.iter().map(|s| (s.t_s, f(s))).collect();
                let style = if dashed {
                    color.stroke_width(1)
                } else {
                    color.stroke_width(2)
                };
                chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(err)?
                    .label(name)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(err)?;
            Ok(())
        };
        panel(
            &panels[0],
            "speed (rpm)",
            vec![
                (
                    "engine",
                    COLORS[0],
                    Box::new(|s: &Sample| s.engine_rpm),
                    false,
                ),
                (
                    "turbine",
                    COLORS[1],
                    Box::new(|s: &Sample| s.turbine_rpm),
                    false,
                ),
                (
                    "output",
                    COLORS[2],
                    Box::new(|s: &Sample| s.output_rpm),
                    false,
                ),
            ],
        )?;
        let mut pressures: Vec<Series<'_>> = Vec::new();
        let mut torques: Vec<Series<'_>> = Vec::new();
        let names: [(&str, &str, &str); 5] = [
            ("C1 cmd", "C1 chamber", "C1"),
            ("C2 cmd", "C2 chamber", "C2"),
            ("C3 cmd", "C3 chamber", "C3"),
            ("B1 cmd", "B1 chamber", "B1"),
            ("B2 cmd", "B2 chamber", "B2"),
        ];
        for e in &used {
            let k = e.index();
            let (cmd, ch, tq) = names[k];
            pressures.push((
                cmd,
                COLORS[k],
                Box::new(move |s: &Sample| s.cmd_bar[k]),
                true,
            ));
            pressures.push((
                ch,
                COLORS[k],
                Box::new(move |s: &Sample| s.chamber_bar[k]),
                false,
            ));
            torques.push((
                tq,
                COLORS[k],
                Box::new(move |s: &Sample| s.torque_nm[k]),
                false,
            ));
        }
        panel(&panels[1], "pressure (bar)", pressures)?;
        panel(&panels[2], "element torque (N m)", torques)?;
        panel(
            &panels[3],
            "acceleration (m/s2)",
            vec![(
                "vehicle",
                COLORS[3],
                Box::new(|s: &Sample| s.accel_m_s2),
                false,
            )],
        )?;
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Tendency curves of a one-at-a-time sweep: each indicator over the swept value, with its
/// Table 5 limit where it has one.
pub fn tendency(
    title: &str,
    x_label: &str,
    xs: &[f64],
    series: &[(&str, Vec<f64>, Option<f64>)],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1000, 260 * series.len().max(1) as u32))
            .into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, ("sans-serif", 20)).map_err(err)?;
        let panels = root.split_evenly((series.len().max(1), 1));
        let (x0, x1) = range(xs.iter().copied());
        for ((name, ys, limit), area) in series.iter().zip(panels.iter()) {
            let (y0, y1) = range(
                ys.iter()
                    .copied()
                    .chain(limit.iter().flat_map(|l| [*l, -*l])),
            );
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(28)
                .y_label_area_size(60)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(err)?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(*name)
                .draw()
                .map_err(err)?;
            if let Some(l) = limit {
                for y in [*l, -*l] {
                    if (y0..=y1).contains(&y) {
                        chart
                            .draw_series(LineSeries::new(
                                vec![(x0, y), (x1, y)],
                                RED.stroke_width(1),
                            ))
                            .map_err(err)?;
                    }
                }
            }
            let pts: Vec<(f64, f64)> = xs.iter().copied().zip(ys.iter().copied()).collect();
            chart
                .draw_series(LineSeries::new(pts.clone(), COLORS[0].stroke_width(2)))
                .map_err(err)?;
            chart
                .draw_series(pts.iter().map(|p| Circle::new(*p, 3, COLORS[0].filled())))
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}
