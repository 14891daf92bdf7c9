//! Configuration snapshots like the seed paper's Fig. 5: the robot's links at
//! six instants, in three orthographic views, with the targets and the
//! obstacles. The links are drawn from the step's base pose, which a base
//! switch moves.

use nalgebra::Vector3;
use plotters::prelude::*;

use super::RunLog;
use crate::geometry::Shape;
use crate::geometry::World;
use crate::kinematics::{forward_kinematics, KinData};
use crate::math::Se3;
use crate::model::Model;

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

/// The links at configuration `q` with the model's base at `base`, and the
/// obstacles' outlines.
fn segments(model: &Model, world: &World, kin: &mut KinData, q: &[f64], base: &Se3) -> (Vec<Segment>, Vec<Segment>) {
    forward_kinematics(model, kin, q);
    let (mut links, mut obstacles) = (Vec::new(), Vec::new());
    for body in &world.bodies {
        let shape = body.joint.map_or(body.shape, |j| body.shape.transformed(&(*base * *kin.joint_prefix(j))));
        let out = if body.joint.is_some() { &mut links } else { &mut obstacles };
        match shape {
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
    (links, obstacles)
}

fn draw(svg: &mut String, model: &Model, log: &RunLog, world: &World) -> Result<(), Box<dyn std::error::Error>> {
    let duration = log.steps.last().map_or(0.0, |s| s.t);
    let instants: Vec<f64> = (0..6).map(|k| duration * k as f64 / 5.0).collect();
    let mut kin = KinData::new(model);
    // One scale for every panel: the extent of everything drawn.
    let mut all = Vec::new();
    let mut frames = Vec::new();
    for &t in &instants {
        let step = log.steps.iter().min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs())).ok_or("empty run")?;
        let (links, obstacles) = segments(model, world, &mut kin, &step.q, &step.base);
        let targets: Vec<Vector3<f64>> = step.target.iter().flatten().map(|g| g.translation).collect();
        all.extend(links.iter().chain(&obstacles).flatten().copied().chain(targets.iter().copied()));
        frames.push((step.t, links, obstacles, targets));
    }
    let (lo, hi) =
        all.iter().fold((Vector3::repeat(f64::INFINITY), Vector3::repeat(f64::NEG_INFINITY)), |(lo, hi), p| {
            (lo.inf(p), hi.sup(p))
        });
    // The same scale on every axis, so the views are not distorted.
    let half = (hi - lo).max() / 2.0 + 0.1;
    let centre = (hi + lo) / 2.0;
    let (lo, hi) = (centre.add_scalar(-half), centre.add_scalar(half));
    let pad = 0.0;
    let root = SVGBackend::with_string(svg, (900, 1500)).into_drawing_area();
    root.fill(&WHITE)?;
    let rows = root.split_evenly((6, 3));
    for (k, area) in rows.iter().enumerate() {
        let (t, links, obstacles, targets) = &frames[k / 3];
        let (name, u, v) = VIEWS[k % 3];
        let mut c = ChartBuilder::on(area)
            .caption(format!("t = {t:.1} s, {name}"), ("sans-serif", 13))
            .margin(6)
            .build_cartesian_2d((lo[u] - pad)..(hi[u] + pad), (lo[v] - pad)..(hi[v] + pad))?;
        let seg = |s: &Segment| vec![(s[0][u], s[0][v]), (s[1][u], s[1][v])];
        c.draw_series(obstacles.iter().map(|s| PathElement::new(seg(s), RGBColor(150, 150, 150).stroke_width(1))))?;
        c.draw_series(links.iter().map(|s| PathElement::new(seg(s), RGBColor(30, 60, 160).stroke_width(3))))?;
        c.draw_series(targets.iter().map(|p| Circle::new((p[u], p[v]), 3, RED.filled())))?;
    }
    root.present()?;
    Ok(())
}
