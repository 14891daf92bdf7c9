//! Configuration snapshots like the seed paper's Fig. 5: the robot's links at
//! six instants, in three orthographic views, with the targets and the
//! obstacles. The links are drawn from the step's base pose, which a base
//! switch moves, and include the rods that join each joint to the joints its
//! link carries (see `skeleton`), so the robot is drawn in one piece. Every
//! panel has axes in metres; the end effectors, their targets and the
//! obstacles are labelled.

use nalgebra::Vector3;
use plotters::prelude::*;

use super::skeleton::sole_effector;
use super::RunLog;
use crate::geometry::{Shape, World};
use crate::kinematics::{forward_kinematics, KinData};
use crate::model::{FrameId, Model};

/// The three views: which world axes go right and up.
const VIEWS: [(&str, usize, usize); 3] = [("front (y–z)", 1, 2), ("side (x–z)", 0, 2), ("top (x–y)", 0, 1)];

/// `snapshots.svg`: a row per instant (six, evenly over the run), a column
/// per view.
pub fn snapshots(model: &Model, log: &RunLog, world: &World) -> String {
    let mut svg = String::new();
    if let Err(e) = draw(&mut svg, model, log, world) {
        return format!("<svg xmlns=\"http://www.w3.org/2000/svg\"><!-- snapshots failed: {e} --></svg>");
    }
    svg
}

/// A line segment in world coordinates.
type Segment = [Vector3<f64>; 2];

/// The end effectors' colours (one per tracked frame, its links too), and
/// the trunk's: the animation's.
pub(crate) const GROUPS: [RGBColor; 6] = [
    RGBColor(37, 99, 235),
    RGBColor(217, 72, 15),
    RGBColor(43, 138, 62),
    RGBColor(174, 62, 201),
    RGBColor(12, 133, 153),
    RGBColor(201, 42, 42),
];
pub(crate) const TRUNK: RGBColor = RGBColor(70, 76, 90);
const OBSTACLE: RGBColor = RGBColor(140, 140, 140);

/// The outline of `shape` as segments.
fn outline(shape: &Shape, out: &mut Vec<Segment>) {
    match *shape {
        Shape::Capsule { a, b, .. } => out.push([a, b]),
        Shape::Sphere { center, radius } => {
            for axis in [Vector3::x(), Vector3::y(), Vector3::z()] {
                out.push([center - axis * radius, center + axis * radius]);
            }
        }
        Shape::Box { pose, half_extents: h } => {
            let corner = |i: usize| {
                let s = |bit: usize| if i >> bit & 1 == 1 { 1.0 } else { -1.0 };
                pose.transform_point(&Vector3::new(s(0) * h.x, s(1) * h.y, s(2) * h.z))
            };
            // The 12 edges join corners that differ in one bit.
            for i in 0..8 {
                for bit in 0..3 {
                    if i >> bit & 1 == 0 {
                        out.push([corner(i), corner(i | 1 << bit)]);
                    }
                }
            }
        }
    }
}

/// A shape's centre, where its label goes.
fn centre(shape: &Shape) -> Vector3<f64> {
    match *shape {
        Shape::Capsule { a, b, .. } => (a + b) / 2.0,
        Shape::Sphere { center, .. } => center,
        Shape::Box { pose, .. } => pose.translation,
    }
}

/// One instant: its time, the links (segment, colour), the end effectors
/// and their targets (name, colour, position).
struct Frame {
    t: f64,
    links: Vec<(Segment, RGBColor)>,
    effectors: Vec<(String, RGBColor, Vector3<f64>)>,
    targets: Vec<(String, RGBColor, Vector3<f64>)>,
}

fn draw(svg: &mut String, model: &Model, log: &RunLog, world: &World) -> Result<(), Box<dyn std::error::Error>> {
    let duration = log.steps.last().map_or(0.0, |s| s.t);
    let instants: Vec<f64> = (0..6).map(|k| duration * k as f64 / 5.0).collect();
    let mut kin = KinData::new(model);
    let pieces = super::skeleton::pieces(model, world);
    let effector_ids: Vec<FrameId> = log.frames.iter().filter_map(|name| model.frame_id(name)).collect();
    let colour = |e: usize| GROUPS[e % GROUPS.len()];
    // A link has its end effector's colour if it moves that one alone.
    let link_colour = |joint| sole_effector(model, &effector_ids, joint).map_or(TRUNK, colour);
    let mut obstacles = Vec::new();
    let mut obstacle_names = Vec::new();
    for body in world.bodies.iter().filter(|b| b.joint.is_none()) {
        outline(&body.shape, &mut obstacles);
        obstacle_names.push((body.name.clone(), centre(&body.shape)));
    }
    // One scale for every panel: the extent of everything drawn.
    let mut all: Vec<Vector3<f64>> = obstacles.iter().flatten().copied().collect();
    let mut frames = Vec::new();
    for &t in &instants {
        let step = log.steps.iter().min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs())).ok_or("empty run")?;
        forward_kinematics(model, &mut kin, &step.q);
        let mut links = Vec::new();
        for piece in &pieces {
            let mut segments = Vec::new();
            outline(&piece.shape.transformed(&(step.base * *kin.joint_prefix(piece.joint))), &mut segments);
            links.extend(segments.into_iter().map(|s| (s, link_colour(piece.joint))));
        }
        let effectors: Vec<_> = effector_ids
            .iter()
            .enumerate()
            .map(|(e, &f)| (model.frame(f).name.clone(), colour(e), (step.base * *kin.frame_pose(f)).translation))
            .collect();
        let targets: Vec<_> = step
            .target
            .iter()
            .enumerate()
            .filter_map(|(e, g)| g.map(|g| (format!("{} target", log.frames[e]), colour(e), g.translation)))
            .collect();
        all.extend(links.iter().flat_map(|(s, _)| s.iter().copied()));
        all.extend(effectors.iter().chain(&targets).map(|p| p.2));
        frames.push(Frame { t: step.t, links, effectors, targets });
    }
    let (lo, hi) =
        all.iter().fold((Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY)), |(lo, hi), p| {
            (lo.inf(p), hi.sup(p))
        });
    // The same scale on every axis, so the views are not distorted.
    let half = (hi - lo).max() / 2.0 + 0.1;
    let centre = (hi + lo) / 2.0;
    let (lo, hi) = (centre.add_scalar(-half), centre.add_scalar(half));
    let root = SVGBackend::with_string(svg, (1020, 1800)).into_drawing_area();
    root.fill(&WHITE)?;
    let (header, body) = root.split_vertically(56);
    legend(&header, &log.frames, &colour)?;
    let panels = body.split_evenly((6, 3));
    let axis_names = ["x (m)", "y (m)", "z (m)"];
    for (k, area) in panels.iter().enumerate() {
        let frame = &frames[k / 3];
        let (name, u, v) = VIEWS[k % 3];
        let mut c = ChartBuilder::on(area)
            .caption(format!("t = {:.1} s, {name}", frame.t), ("sans-serif", 14))
            .margin(4)
            .x_label_area_size(34)
            .y_label_area_size(44)
            .build_cartesian_2d(lo[u]..hi[u], lo[v]..hi[v])?;
        c.configure_mesh()
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(215, 215, 215))
            .x_labels(5)
            .y_labels(5)
            .x_desc(axis_names[u])
            .y_desc(axis_names[v])
            .label_style(("sans-serif", 11))
            .axis_desc_style(("sans-serif", 12))
            .x_label_formatter(&|x| format!("{x:.1}"))
            .y_label_formatter(&|x| format!("{x:.1}"))
            .draw()?;
        let seg = |s: &Segment| vec![(s[0][u], s[0][v]), (s[1][u], s[1][v])];
        c.draw_series(obstacles.iter().map(|s| PathElement::new(seg(s), OBSTACLE.stroke_width(1))))?;
        c.draw_series(frame.links.iter().map(|(s, col)| PathElement::new(seg(s), col.stroke_width(3))))?;
        for (_, col, p) in &frame.targets {
            c.draw_series(std::iter::once(Circle::new((p[u], p[v]), 5, col.stroke_width(2))))?;
        }
        for (_, col, p) in &frame.effectors {
            c.draw_series(std::iter::once(Circle::new((p[u], p[v]), 3, col.filled())))?;
        }
        let text = |s: &str, col: RGBColor, p: &Vector3<f64>, dx: i32, dy: i32| {
            EmptyElement::at((p[u], p[v]))
                + Text::new(s.to_string(), (dx, dy), ("sans-serif", 11).into_font().color(&col))
        };
        c.draw_series(frame.effectors.iter().map(|(n, col, p)| text(n, *col, p, 6, -12)))?;
        // The targets and obstacles move little: named in the first row, to keep the others clear.
        if k < 3 {
            c.draw_series(frame.targets.iter().map(|(n, col, p)| text(n, *col, p, 6, 2)))?;
            c.draw_series(obstacle_names.iter().map(|(n, p)| text(n, RGBColor(90, 90, 90), p, -10, -4)))?;
        }
    }
    root.present()?;
    Ok(())
}

/// The key above the panels: an end effector's dot and its target's ring
/// per tracked frame, the trunk and the obstacles.
fn legend(
    area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
    frames: &[String],
    colour: &dyn Fn(usize) -> RGBColor,
) -> Result<(), Box<dyn std::error::Error>> {
    let font = ("sans-serif", 13).into_font();
    area.draw(&Text::new("Configuration snapshots (lengths in m)", (12, 6), ("sans-serif", 17).into_font()))?;
    let mut x = 12;
    let y = 36;
    for (e, name) in frames.iter().enumerate() {
        let col = colour(e);
        area.draw(&PathElement::new(vec![(x, y), (x + 22, y)], col.stroke_width(3)))?;
        area.draw(&Circle::new((x + 30, y), 3, col.filled()))?;
        area.draw(&Circle::new((x + 42, y), 5, col.stroke_width(2)))?;
        let label = format!("{name}: its links, • end effector, ○ target");
        area.draw(&Text::new(label.clone(), (x + 52, y - 7), font.clone()))?;
        x += 60 + 7 * label.chars().count() as i32;
    }
    area.draw(&PathElement::new(vec![(x, y), (x + 22, y)], TRUNK.stroke_width(3)))?;
    area.draw(&Text::new("shared links", (x + 28, y - 7), font.clone()))?;
    x += 130;
    area.draw(&PathElement::new(vec![(x, y), (x + 22, y)], OBSTACLE.stroke_width(1)))?;
    area.draw(&Text::new("obstacles", (x + 28, y - 7), font))?;
    Ok(())
}
