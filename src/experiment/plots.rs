//! SVG plots of a run (plotters): joint positions within their limits,
//! tracking errors, manipulability, torques and clearance.
//!
//! Every figure is one or more panels stacked over a shared time axis, with
//! the legend in a column of its own right of the panels, so it never covers
//! data. Each panel has one quantity in one unit (a position error in mm and
//! an orientation error in mrad are two panels); a panel whose values span
//! more than two decades has a log axis. Ticks are plain numbers in the
//! panel's unit with an SI prefix chosen for the range (engineering
//! notation), never `-0`. The joints' colours come from [`PALETTE`], whose
//! every colour stands out on white, in blocks of one hue family per branch
//! (the joints that move one end effector alone), told apart within a block
//! by shade and dash.

use plotters::coord::Shift;
use plotters::prelude::*;

use super::skeleton::sole_effector;
use super::RunLog;
use crate::model::{FrameId, JointId, Model};

/// One curve: its label and its points (t, value).
pub(crate) type Series = (String, Vec<(f64, f64)>);

/// Hue families, three shades each, dark to light; every shade has a
/// contrast ratio of at least 3 against white (WCAG's bar for graphics), and
/// the families (blue, vermilion, bluish green, reddish purple, brown, grey)
/// stay apart for colour-blind readers, shade and dash doing the rest.
pub(crate) const PALETTE: [[RGBColor; 3]; 6] = [
    [RGBColor(8, 48, 107), RGBColor(33, 102, 172), RGBColor(67, 130, 200)],
    [RGBColor(127, 39, 4), RGBColor(196, 72, 0), RGBColor(204, 102, 40)],
    [RGBColor(0, 80, 50), RGBColor(0, 122, 90), RGBColor(40, 150, 110)],
    [RGBColor(110, 0, 90), RGBColor(160, 50, 140), RGBColor(190, 90, 170)],
    [RGBColor(90, 60, 30), RGBColor(130, 90, 50), RGBColor(160, 115, 70)],
    [RGBColor(30, 30, 30), RGBColor(85, 85, 85), RGBColor(120, 120, 120)],
];

/// Dash patterns (dash, gap in px; 0: solid) that tell apart series of one shade.
const DASHES: [(u32, u32); 2] = [(0, 0), (7, 4)];

/// How a series is drawn: colour, dash, width.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Style {
    /// The line's colour.
    pub colour: RGBColor,
    /// Dash and gap lengths, px; (0, 0) draws a solid line.
    pub dash: (u32, u32),
    /// The stroke width, px.
    pub width: u32,
}

/// A series with its style, and the legend group it is listed under.
pub(crate) struct Curve {
    /// The curve's name in the legend (a joint's, a frame's).
    pub label: String,
    /// The legend heading it is listed under (`moves E2 alone`, `end
    /// effectors`); empty for none.
    pub group: String,
    /// How it is drawn.
    pub style: Style,
    /// Its points (t in s, value in the panel's unit).
    pub points: Vec<(f64, f64)>,
}

/// A horizontal reference line (a limit, the safety distance), in the legend.
pub(crate) struct Mark {
    /// The line's entry in the legend (`safety distance d_s = 30 mm`).
    pub label: String,
    /// Where it is drawn, in the panel's unit.
    pub value: f64,
}

/// One panel: the quantity and its SI unit (`m`, `rad`, `N·m`; "" for none,
/// shown with the SI prefix its values call for), its curves and marks.
pub(crate) struct Panel {
    /// What the axis shows (`position within its range`); empty for none.
    pub quantity: String,
    /// The SI unit of the values, without a prefix.
    pub unit: String,
    /// The curves drawn.
    pub curves: Vec<Curve>,
    /// The reference lines drawn.
    pub marks: Vec<Mark>,
    /// Lets the panel choose a log axis when the values span decades.
    pub log_ok: bool,
}

/// The style of series `k` in a block of hue family `family`.
pub(crate) fn block_style(family: usize, k: usize) -> Style {
    let shades = &PALETTE[family % PALETTE.len()];
    Style { colour: shades[k % 3], dash: DASHES[(k / 3) % DASHES.len()], width: 2 }
}

/// Per joint of `model`: the group it is listed under (the one tracked frame
/// it moves alone, else `shared`) and its style, one hue family per group.
fn joint_styles(model: &Model, log: &RunLog) -> Vec<(String, Style)> {
    let frames: Vec<FrameId> = log.frames.iter().filter_map(|f| model.frame_id(f)).collect();
    let mut seen = vec![0usize; frames.len() + 1];
    model
        .joint_ids()
        .map(|j| {
            let g = sole_effector(model, &frames, j);
            let slot = g.map_or(frames.len(), |e| e);
            let k = seen[slot];
            seen[slot] += 1;
            // The shared links get the last family (greys), each frame's branch one of the others.
            let (name, family) = match g {
                Some(e) => (format!("moves {} alone", log.frames[e]), e % (PALETTE.len() - 1)),
                None => ("shared (trunk)".to_string(), PALETTE.len() - 1),
            };
            (name, block_style(family, k))
        })
        .collect()
}

/// The plots of a run, as (file name, SVG text).
pub fn plots(model: &Model, log: &RunLog, safety: f64) -> Vec<(&'static str, String)> {
    let styles = joint_styles(model, log);
    let times = || log.steps.iter().map(|s| s.t);
    let column = |value: &dyn Fn(&super::StepRecord) -> f64| -> Vec<(f64, f64)> {
        times().zip(log.steps.iter().map(value)).collect()
    };
    let joint_curves = |joints: &[JointId], value: &dyn Fn(&super::StepRecord, usize) -> f64| -> Vec<Curve> {
        let mut order: Vec<JointId> = joints.to_vec();
        let style = |j: JointId| &styles[j.index()];
        // Grouped per branch in the legend, the shared links first.
        order.sort_by_key(|&j| (style(j).0 != "shared (trunk)", style(j).0.clone(), j));
        order
            .into_iter()
            .map(|j| Curve {
                label: model.joint(j).name.clone(),
                group: style(j).0.clone(),
                style: style(j).1,
                points: column(&|s| value(s, j.index())),
            })
            .collect()
    };
    let all: Vec<JointId> = model.joint_ids().collect();
    // Positions as a fraction of each joint's range: the limits are 0 and 1.
    let fraction = |s: &super::StepRecord, j: usize| {
        let l = &model.joint(JointId::new(j)).limits;
        let span = l.upper - l.lower;
        if span.is_finite() && span > 0.0 {
            (s.q[j] - l.lower) / span
        } else {
            0.5
        }
    };
    let joints = Panel {
        quantity: "position within its range".into(),
        unit: String::new(),
        curves: joint_curves(&all, &fraction),
        marks: vec![
            Mark { label: "lower limit (0)".into(), value: 0.0 },
            Mark { label: "upper limit (1)".into(), value: 1.0 },
        ],
        log_ok: false,
    };
    let effector = |e: usize, k: usize| block_style(e % (PALETTE.len() - 1), k);
    let effector_curves = |value: &dyn Fn(&super::StepRecord, usize) -> f64| -> Vec<Curve> {
        let curve = |(e, f): (usize, &String)| Curve {
            label: f.clone(),
            group: "end effectors".into(),
            style: effector(e, 1),
            points: column(&|s| value(s, e)),
        };
        log.frames.iter().enumerate().map(curve).collect()
    };
    let error_panel = |quantity: &str, unit: &str, per_frame: fn(&super::StepRecord) -> &Vec<f64>, grasp: bool| {
        let mut curves = effector_curves(&|s, e| per_frame(s)[e]);
        for (i, g) in log.grasps.iter().enumerate() {
            curves.push(Curve {
                label: format!("grasp {g}"),
                group: "grasps".into(),
                style: block_style(PALETTE.len() - 1, i),
                points: column(&|s| if grasp { s.grasp_position_error[i] } else { s.grasp_orientation_error[i] }),
            });
        }
        Panel { quantity: quantity.into(), unit: unit.into(), curves, marks: Vec::new(), log_ok: true }
    };
    let tracking = vec![
        error_panel("position error", "m", |s| &s.position_error, true),
        error_panel("orientation error", "rad", |s| &s.orientation_error, false),
    ];
    let manipulability = Panel {
        quantity: "manipulability w".into(),
        unit: String::new(),
        curves: effector_curves(&|s, e| s.manipulability[e]),
        marks: Vec::new(),
        log_ok: false,
    };
    // Revolute joints carry torques (N·m), prismatic ones forces (N): a panel each.
    let (revolute, prismatic): (Vec<JointId>, Vec<JointId>) =
        all.iter().partition(|&&j| model.joint(j).kind == crate::model::JointKind::Revolute);
    let mut torque = Vec::new();
    for (joints, quantity, unit) in [(&revolute, "torque", "N·m"), (&prismatic, "force", "N")] {
        if !joints.is_empty() {
            torque.push(Panel {
                quantity: quantity.into(),
                unit: unit.into(),
                curves: joint_curves(joints, &|s, j| s.torque[j]),
                marks: Vec::new(),
                log_ok: false,
            });
        }
    }
    let clearance: Vec<(f64, f64)> =
        log.steps.iter().filter(|s| s.min_clearance.is_finite()).map(|s| (s.t, s.min_clearance)).collect();
    let mut out = vec![
        ("joints.svg", figure("Joint positions within their limits", &[joints])),
        ("tracking.svg", figure("Tracking errors", &tracking)),
        ("manipulability.svg", figure("Manipulability", &[manipulability])),
        ("torque.svg", figure("Joint torques and forces", &torque)),
    ];
    if !clearance.is_empty() {
        let panel = Panel {
            quantity: "clearance".into(),
            unit: "m".into(),
            curves: vec![Curve {
                label: "closest pair".into(),
                group: String::new(),
                style: block_style(0, 0),
                points: clearance,
            }],
            marks: vec![Mark { label: format!("safety distance d_s = {}", engineering(safety, "m")), value: safety }],
            log_ok: false,
        };
        out.push(("clearance.svg", figure("Clearance", &[panel])));
    }
    out
}

/// A line chart of `series` against time, with dashed horizontal lines at
/// `marks`, in one panel of the quantity `y_desc` (its unit, or a name).
pub(crate) fn chart(title: &str, y_desc: &str, series: &[Series], marks: &[f64]) -> String {
    let unit = if ["m", "rad", "N·m", "N", "s"].contains(&y_desc) { y_desc } else { "" };
    let panel = Panel {
        quantity: if unit.is_empty() { y_desc.to_string() } else { String::new() },
        unit: unit.to_string(),
        curves: series
            .iter()
            .enumerate()
            .map(|(k, (label, points))| Curve {
                label: label.clone(),
                group: String::new(),
                style: block_style(k, k / PALETTE.len()),
                points: points.clone(),
            })
            .collect(),
        marks: marks.iter().map(|&m| Mark { label: format!("reference {}", engineering(m, unit)), value: m }).collect(),
        log_ok: false,
    };
    figure(title, &[panel])
}

/// An SI prefix for values up to `magnitude`: the factor to multiply by and
/// the prefix (engineering notation: powers of 1000).
fn prefix(magnitude: f64) -> (f64, &'static str) {
    const PREFIXES: [(i32, &str); 9] =
        [(-15, "f"), (-12, "p"), (-9, "n"), (-6, "µ"), (-3, "m"), (0, ""), (3, "k"), (6, "M"), (9, "G")];
    if !(magnitude.is_finite() && magnitude > 0.0) {
        return (1.0, "");
    }
    let e = ((magnitude.log10() + 1e-9).floor() as i32).div_euclid(3) * 3;
    let e = e.clamp(-15, 9);
    let p = PREFIXES.iter().find(|(x, _)| *x == e).map_or("", |p| p.1);
    (10f64.powi(-e), p)
}

/// `x` with three significant digits in engineering notation and `unit`:
/// `50 mm`, `1.23 µrad`.
pub(crate) fn engineering(x: f64, unit: &str) -> String {
    if unit.is_empty() {
        return plain(x, 3);
    }
    let (scale, p) = prefix(x.abs());
    format!("{} {p}{unit}", plain(x * scale, 3))
}

/// `x` to `digits` significant digits, without trailing zeros or `-0`.
fn plain(x: f64, digits: i32) -> String {
    if x == 0.0 || !x.is_finite() {
        return if x.is_finite() { "0".into() } else { x.to_string() };
    }
    let decimals = (digits - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    tidy(format!("{x:.decimals$}"))
}

/// Trailing zeros and a `-` before zero removed.
fn tidy(s: String) -> String {
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s.trim_start_matches('-').chars().all(|c| c == '0' || c == '.') {
        "0".into()
    } else {
        s
    }
}

/// A tick label for `v` on an axis whose ticks are `step` apart: enough
/// decimals for the step, never `-0`.
fn tick(v: f64, step: f64) -> String {
    let decimals = if step > 0.0 && step.is_finite() { (-(step.log10() - 1e-9).floor()).max(0.0) as usize } else { 2 };
    tidy(format!("{v:.decimals$}"))
}

/// A tick label on a log axis: a plain number from 0.001 to 9999, else a
/// power of ten (`10⁻⁵`) or `2·10⁻⁵`.
fn log_tick(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) || (1e-3..1e4).contains(&v) {
        return plain(v, 2);
    }
    let e = (v.log10() + 1e-9).floor() as i32;
    let m = v / 10f64.powi(e);
    let superscript: String = e
        .to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d.to_digit(10).unwrap_or(0) as usize],
        })
        .collect();
    if (m - 1.0).abs() < 1e-6 {
        format!("10{superscript}")
    } else {
        format!("{}·10{superscript}", plain(m, 2))
    }
}

/// The SVG of a figure: `panels` stacked over a shared time axis, the legend
/// right of them. A drawing error (none is expected for finite data) becomes
/// an SVG comment rather than a failed run.
pub(crate) fn figure(title: &str, panels: &[Panel]) -> String {
    let mut svg = String::new();
    if let Err(e) = draw(&mut svg, title, panels) {
        return format!("<svg xmlns=\"http://www.w3.org/2000/svg\"><!-- plot failed: {e} --></svg>");
    }
    svg
}

/// Width of the legend column (px).
pub(crate) const LEGEND_WIDTH: u32 = 230;
/// Width of the plotting column (px).
pub(crate) const PLOT_WIDTH: u32 = 860;

fn draw(svg: &mut String, title: &str, panels: &[Panel]) -> Result<(), Box<dyn std::error::Error>> {
    let height = (60 + 340 * panels.len().max(1) as u32).max(60 + legend_height(panels));
    let root = SVGBackend::with_string(svg, (PLOT_WIDTH + LEGEND_WIDTH, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let (head, rest) = root.split_vertically(40);
    head.draw(&Text::new(title.to_string(), (16, 10), ("sans-serif", 22).into_font()))?;
    let (plots, legend_area) = rest.split_horizontally(PLOT_WIDTH);
    let t_end = panels
        .iter()
        .flat_map(|p| &p.curves)
        .flat_map(|c| &c.points)
        .map(|p| p.0)
        .filter(|t| t.is_finite())
        .fold(0.0, f64::max)
        .max(1e-9);
    let areas = plots.split_evenly((panels.len().max(1), 1));
    for (k, (panel, area)) in panels.iter().zip(&areas).enumerate() {
        draw_panel(area, panel, t_end, k + 1 == panels.len())?;
    }
    draw_legend(&legend_area, panels)?;
    root.present()?;
    Ok(())
}

/// The description of a panel's y axis: quantity and unit with its prefix.
fn y_desc(panel: &Panel, prefix: &str) -> String {
    match (panel.quantity.is_empty(), panel.unit.is_empty()) {
        (_, true) => panel.quantity.clone(),
        (true, false) => format!("{prefix}{}", panel.unit),
        (false, false) => format!("{} ({prefix}{})", panel.quantity, panel.unit),
    }
}

/// A panel's y range, and the floor of its log axis if it has one.
struct Axis {
    lo: f64,
    hi: f64,
    log_floor: Option<f64>,
}

/// The y range of `panel`'s finite values and marks; a log axis when the
/// panel allows one, no value is negative and the positive ones span more
/// than two decades. Its floor is the smallest positive value, but at most
/// six decades below the largest: lower values, zero among them, are drawn
/// on the floor (the legend says so).
fn axis(panel: &Panel) -> Axis {
    let finite = || panel.curves.iter().flat_map(|c| &c.points).map(|p| p.1).filter(|y| y.is_finite());
    let values = || finite().chain(panel.marks.iter().map(|m| m.value).filter(|v| v.is_finite()));
    let (mut lo, mut hi) = values().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let positive = || finite().filter(|&y| y > 0.0);
    let (plo, phi) = positive().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let log = panel.log_ok && lo >= 0.0 && plo.is_finite() && phi / plo > 100.0;
    let log_floor = log.then(|| plo.max(phi * 1e-6) * 0.8);
    Axis { lo, hi: if log { phi } else { hi }, log_floor }
}

fn draw_panel(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    panel: &Panel,
    t_end: f64,
    last: bool,
) -> Result<(), Box<dyn std::error::Error>> {
    let Axis { lo, hi, log_floor } = axis(panel);
    let (scale, p) = if panel.unit.is_empty() { (1.0, "") } else { prefix(lo.abs().max(hi.abs())) };
    let desc = y_desc(panel, p);
    let x_desc = if last { "t (s)" } else { "" };
    let mut builder = ChartBuilder::on(area);
    builder.margin_left(8).margin_right(16).margin_top(8).x_label_area_size(40).y_label_area_size(78);
    // The same mesh on a log and a linear axis (two types, hence a macro).
    macro_rules! mesh_style {
        ($m:expr) => {
            $m.x_desc(x_desc)
                .y_desc(desc.as_str())
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 15))
                .light_line_style(RGBColor(240, 240, 240))
                .bold_line_style(RGBColor(220, 220, 220))
        };
    }
    if let Some(floor) = log_floor {
        let top = hi * 1.25;
        let mut c = builder.build_cartesian_2d(0.0..t_end, (floor * scale..top * scale).log_scale())?;
        let mut mesh = c.configure_mesh();
        mesh_style!(mesh)
            .y_label_formatter(&|v: &f64| log_tick(*v))
            .x_label_formatter(&|v: &f64| tick(*v, t_end / 10.0))
            .draw()?;
        draw_lines(&mut c, panel, scale, t_end, log_floor)?;
    } else {
        let pad = ((hi - lo) * 0.05).max(1e-12 * hi.abs().max(1.0));
        let (y0, y1) = ((lo - pad) * scale, (hi + pad) * scale);
        let mut c = builder.build_cartesian_2d(0.0..t_end, y0..y1)?;
        let step = nice_step((y1 - y0) / 8.0);
        let mut mesh = c.configure_mesh();
        mesh_style!(mesh)
            .y_label_formatter(&|v: &f64| tick(*v, step))
            .x_label_formatter(&|v: &f64| tick(*v, t_end / 10.0))
            .draw()?;
        draw_lines(&mut c, panel, scale, t_end, None)?;
    }
    Ok(())
}

/// `panel`'s curves and marks, values times `scale`; on a log axis with
/// floor `floor` the values below it are drawn on it and marks at or below
/// zero are left out.
fn draw_lines<DB: DrawingBackend, X, Y>(
    c: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    panel: &Panel,
    scale: f64,
    t_end: f64,
    floor: Option<f64>,
) -> Result<(), Box<dyn std::error::Error>>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
    DB::ErrorType: 'static,
{
    for curve in &panel.curves {
        let shown = |y: f64| floor.map_or(y * scale, |f| (y * scale).max(f * scale));
        let pts: Vec<(f64, f64)> =
            curve.points.iter().filter(|p| p.1.is_finite()).map(|&(t, y)| (t, shown(y))).collect();
        draw_curve(c, pts, curve.style)?;
    }
    for m in panel.marks.iter().filter(|m| floor.is_none() || m.value > 0.0) {
        draw_curve(c, vec![(0.0, m.value * scale), (t_end, m.value * scale)], MARK)?;
    }
    Ok(())
}

/// The step plotters' ticks are near: 1, 2 or 5 times a power of ten.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0].into_iter().map(|m| m * p).find(|&s| s >= raw * 0.999).unwrap_or(10.0 * p)
}

/// Reference lines: black, dashed.
const MARK: Style = Style { colour: BLACK, dash: (6, 4), width: 1 };

fn draw_curve<DB: DrawingBackend, X, Y>(
    c: &mut ChartContext<'_, DB, Cartesian2d<X, Y>>,
    pts: Vec<(f64, f64)>,
    style: Style,
) -> Result<(), Box<dyn std::error::Error>>
where
    X: Ranged<ValueType = f64>,
    Y: Ranged<ValueType = f64>,
    DB::ErrorType: 'static,
{
    let stroke = style.colour.stroke_width(style.width);
    if style.dash.0 == 0 {
        c.draw_series(LineSeries::new(pts, stroke))?;
    } else {
        c.draw_series(DashedLineSeries::new(pts, style.dash.0, style.dash.1, stroke))?;
    }
    Ok(())
}

/// The height of the legend column (px), as [`draw_legend`] lays it out.
fn legend_height(panels: &[Panel]) -> u32 {
    let mut y = 12;
    for panel in panels {
        y += if panels.len() > 1 { 20 } else { 0 };
        let mut groups: Vec<&String> = panel.curves.iter().map(|c| &c.group).filter(|g| !g.is_empty()).collect();
        groups.dedup();
        y += 18 * groups.len() as u32 + 19 * (panel.curves.len() + panel.marks.len()) as u32 + 12;
        y += if axis(panel).log_floor.is_some() { 34 } else { 0 };
    }
    y + 8
}

/// The legend column: per panel its quantity, then its curves under their
/// group headings, then its reference lines.
fn draw_legend(area: &DrawingArea<SVGBackend<'_>, Shift>, panels: &[Panel]) -> Result<(), Box<dyn std::error::Error>> {
    let (x, mut y) = (8, 12);
    let font = ("sans-serif", 14).into_font();
    let bold = ("sans-serif", 14).into_font().style(FontStyle::Bold);
    let grey = ("sans-serif", 13).into_font().color(&RGBColor(90, 90, 90));
    let sample = |y: i32, style: Style| -> Result<(), Box<dyn std::error::Error>> {
        let stroke = style.colour.stroke_width(style.width.max(2));
        if style.dash.0 == 0 {
            area.draw(&PathElement::new(vec![(x, y), (x + 34, y)], stroke))?;
        } else {
            let (d, g) = (style.dash.0 as i32, style.dash.1 as i32);
            let mut s = x;
            while s < x + 34 {
                area.draw(&PathElement::new(vec![(s, y), ((s + d).min(x + 34), y)], stroke))?;
                s += d + g;
            }
        }
        Ok(())
    };
    for panel in panels {
        if panels.len() > 1 {
            area.draw(&Text::new(panel.quantity.clone(), (x, y), bold.clone()))?;
            y += 20;
        }
        let mut group = None;
        for curve in &panel.curves {
            if !curve.group.is_empty() && group != Some(&curve.group) {
                area.draw(&Text::new(curve.group.clone(), (x, y), grey.clone()))?;
                y += 18;
                group = Some(&curve.group);
            }
            sample(y + 8, curve.style)?;
            area.draw(&Text::new(curve.label.clone(), (x + 42, y), font.clone()))?;
            y += 19;
        }
        for m in &panel.marks {
            sample(y + 8, MARK)?;
            area.draw(&Text::new(m.label.clone(), (x + 42, y), font.clone()))?;
            y += 19;
        }
        if let Some(floor) = axis(panel).log_floor {
            let note = format!("log axis; values under {} drawn", engineering(floor, &panel.unit));
            area.draw(&Text::new(note, (x, y), grey.clone()))?;
            area.draw(&Text::new("on its floor (zero among them)", (x, y + 16), grey.clone()))?;
            y += 34;
        }
        y += 12;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_in_engineering_notation_without_negative_zero() {
        assert_eq!(engineering(0.05, "m"), "50 mm");
        assert_eq!(engineering(1.234e-6, "rad"), "1.23 µrad");
        assert_eq!(engineering(2.5, "N·m"), "2.5 N·m");
        assert_eq!(tick(-0.0001, 0.5), "0");
        assert_eq!(tick(-1.5, 0.5), "-1.5");
        assert_eq!(tick(20.0, 5.0), "20");
        assert_eq!(plain(0.000123, 2), "0.00012");
        assert_eq!(nice_step(0.37), 0.5);
        assert_eq!(
            (log_tick(1e-5), log_tick(2e-7), log_tick(0.01), log_tick(1e5)),
            ("10⁻⁵".into(), "2·10⁻⁷".into(), "0.01".into(), "10⁵".into())
        );
    }

    /// WCAG relative luminance and contrast against white.
    fn contrast(c: RGBColor) -> f64 {
        let lin = |v: u8| {
            let v = v as f64 / 255.0;
            if v <= 0.03928 {
                v / 12.92
            } else {
                ((v + 0.055) / 1.055).powf(2.4)
            }
        };
        let l = 0.2126 * lin(c.0) + 0.7152 * lin(c.1) + 0.0722 * lin(c.2);
        1.05 / (l + 0.05)
    }

    #[test]
    fn every_palette_colour_stands_out_on_white() {
        for c in PALETTE.iter().flatten() {
            assert!(contrast(*c) >= 3.0, "{c:?}: contrast {}", contrast(*c));
        }
    }
}
