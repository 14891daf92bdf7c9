//! SVG plots of a run (plotters): joint positions within their limits,
//! tracking errors, manipulability, torques and clearance.

use plotters::prelude::*;

use super::RunLog;
use crate::model::Model;

/// One curve: its label and its points (t, value).
pub(crate) type Series = (String, Vec<(f64, f64)>);

/// The plots of a run, as (file name, SVG text).
pub fn plots(model: &Model, log: &RunLog, safety: f64) -> Vec<(&'static str, String)> {
    let t = |s: &super::StepRecord| s.t;
    let per_joint = |value: &dyn Fn(&super::StepRecord, usize) -> f64| -> Vec<Series> {
        model
            .joints()
            .iter()
            .enumerate()
            .map(|(j, joint)| (joint.name.clone(), log.steps.iter().map(|s| (t(s), value(s, j))).collect()))
            .collect()
    };
    let per_frame = |value: &dyn Fn(&super::StepRecord, usize) -> f64, what: &str| -> Vec<Series> {
        log.frames
            .iter()
            .enumerate()
            .map(|(i, f)| (format!("{f} {what}"), log.steps.iter().map(|s| (t(s), value(s, i))).collect()))
            .collect()
    };
    // Positions as a fraction of each joint's range: the limits are 0 and 1.
    let range = |j: usize| {
        let l = &model.joint(j).limits;
        (l.lower, l.upper - l.lower)
    };
    let joints = per_joint(&|s, j| {
        let (lo, span) = range(j);
        if span.is_finite() && span > 0.0 {
            (s.q[j] - lo) / span
        } else {
            0.5
        }
    });
    let mut errors = per_frame(&|s, i| s.position_error[i], "position (m)");
    errors.extend(per_frame(&|s, i| s.orientation_error[i], "orientation (rad)"));
    for (i, g) in log.grasps.iter().enumerate() {
        errors.push((
            format!("grasp {g} position (m)"),
            log.steps.iter().map(|s| (s.t, s.grasp_position_error[i])).collect(),
        ));
        errors.push((
            format!("grasp {g} orientation (rad)"),
            log.steps.iter().map(|s| (s.t, s.grasp_orientation_error[i])).collect(),
        ));
    }
    let clearance: Vec<Series> = vec![(
        "closest pair (m)".into(),
        log.steps.iter().filter(|s| s.min_clearance.is_finite()).map(|s| (s.t, s.min_clearance)).collect(),
    )];
    let mut out = vec![
        ("joints.svg", chart("Joint positions within their limits", "fraction of range", &joints, &[0.0, 1.0])),
        ("tracking.svg", chart("Tracking errors", "error", &errors, &[])),
        ("manipulability.svg", chart("Manipulability", "w", &per_frame(&|s, i| s.manipulability[i], ""), &[])),
        ("torque.svg", chart("Joint torques", "N·m or N", &per_joint(&|s, j| s.torque[j]), &[])),
    ];
    if !clearance[0].1.is_empty() {
        out.push(("clearance.svg", chart("Clearance", "m", &clearance, &[safety])));
    }
    out
}

/// A line chart of `series` against time, with dashed horizontal lines at
/// `marks`. A drawing error (none is expected for finite data) becomes an
/// SVG comment rather than a failed run.
pub(crate) fn chart(title: &str, y_desc: &str, series: &[Series], marks: &[f64]) -> String {
    let mut svg = String::new();
    if let Err(e) = draw(&mut svg, title, y_desc, series, marks) {
        return format!("<svg xmlns=\"http://www.w3.org/2000/svg\"><!-- plot failed: {e} --></svg>");
    }
    svg
}

fn draw(
    svg: &mut String,
    title: &str,
    y_desc: &str,
    series: &[Series],
    marks: &[f64],
) -> Result<(), Box<dyn std::error::Error>> {
    let points = || series.iter().flat_map(|(_, p)| p.iter()).filter(|(_, y)| y.is_finite());
    let t_end = points().map(|p| p.0).fold(0.0, f64::max).max(1e-9);
    let (mut lo, mut hi) = points()
        .map(|p| p.1)
        .chain(marks.iter().copied())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-12);
    let root = SVGBackend::with_string(svg, (900, 420)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut c = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..t_end, (lo - pad)..(hi + pad))?;
    let scientific = (hi - lo).abs() < 1e-2 || hi.abs().max(lo.abs()) >= 1e4;
    let label = |v: &f64| if scientific { format!("{v:.1e}") } else { format!("{v:.2}") };
    c.configure_mesh().x_desc("t (s)").y_desc(y_desc).y_label_formatter(&label).draw()?;
    for &m in marks {
        c.draw_series(DashedLineSeries::new(vec![(0.0, m), (t_end, m)], 6, 4, BLACK.stroke_width(1)))?;
    }
    for (k, (label, pts)) in series.iter().enumerate() {
        let color = Palette99::pick(k).to_rgba();
        c.draw_series(LineSeries::new(pts.iter().copied().filter(|p| p.1.is_finite()), color.stroke_width(1)))?
            .label(label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    c.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw()?;
    root.present()?;
    Ok(())
}
