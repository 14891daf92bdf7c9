//! The figures of a run say what they promise: the robot in one piece in
//! `snapshots.svg` and `animation.html`, position and orientation errors on
//! panels of their own with units, legends beside the data, no pale colours,
//! the safety distance in the legend, no `-0` tick, labels in the snapshots;
//! and `trident plot` redraws the plots of a run folder as the run drew them.

#![cfg(feature = "cli")]

mod common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::{trident, trident_at};

use serde_json::Value;

/// `trident run PROBLEM` (a path from the repository's root) into a fresh
/// temporary folder named by `tag`.
fn run_into(problem: &str, tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("trident-figures{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let o = trident_at(Path::new(env!("CARGO_MANIFEST_DIR")), &["run", problem, "--out", dir.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    dir
}

/// `trident run problems/cabinet.toml` once, into a folder of its own.
fn cabinet_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| run_into("problems/cabinet.toml", ""))
}

fn read(file: &str) -> String {
    std::fs::read_to_string(cabinet_dir().join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

/// The value of attribute `name` in the tag `tag`.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    Some(&tag[start..start + tag[start..].find('"')?])
}

/// Every `<text>` of an SVG: (x, y, text).
fn texts(svg: &str) -> Vec<(f64, f64, String)> {
    svg.split("<text")
        .skip(1)
        .map(|rest| {
            let (tag, body) = rest.split_once('>').unwrap();
            let x = attr(tag, "x").unwrap().parse().unwrap();
            let y = attr(tag, "y").unwrap().parse().unwrap();
            (x, y, body[..body.find("</text>").unwrap()].trim().to_string())
        })
        .collect()
}

/// A `<polyline>`: stroke, stroke width, points.
type Polyline = (String, f64, Vec<(f64, f64)>);

/// Every `<polyline>` of an SVG.
fn polylines(svg: &str) -> Vec<Polyline> {
    svg.split("<polyline")
        .skip(1)
        .map(|rest| {
            let tag = &rest[..rest.find("/>").unwrap()];
            let points = attr(tag, "points")
                .unwrap()
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect();
            (attr(tag, "stroke").unwrap().to_uppercase(), attr(tag, "stroke-width").unwrap().parse().unwrap(), points)
        })
        .collect()
}

/// The right edge of the plotting areas: the largest x of a grid line.
fn plot_right_edge(svg: &str) -> f64 {
    svg.split("<line")
        .skip(1)
        .map(|rest| {
            let tag = &rest[..rest.find("/>").unwrap()];
            let x = |k| attr(tag, k).unwrap().parse::<f64>().unwrap();
            x("x1").max(x("x2"))
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// WCAG contrast ratio of `#RRGGBB` against white.
fn contrast(hex: &str) -> f64 {
    let channel = |k: usize| {
        let v = u8::from_str_radix(&hex[1 + 2 * k..3 + 2 * k], 16).unwrap() as f64 / 255.0;
        if v <= 0.03928 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    let l = 0.2126 * channel(0) + 0.7152 * channel(1) + 0.0722 * channel(2);
    1.05 / (l + 0.05)
}

#[test]
fn position_and_orientation_errors_have_panels_of_their_own_with_units_and_log_axes() {
    let svg = read("tracking.svg");
    let t = texts(&svg);
    let find =
        |prefix: &str| t.iter().find(|(_, _, s)| s.starts_with(prefix)).unwrap_or_else(|| panic!("no `{prefix}`"));
    let position = find("position error (");
    let orientation = find("orientation error (");
    // The unit, with an SI prefix: m, mm, µm...; rad, mrad, µrad...
    let unit = |s: &str| s[s.find('(').unwrap() + 1..s.len() - 1].to_string();
    assert!(["m", "mm", "µm", "nm"].contains(&unit(&position.2).as_str()), "{}", position.2);
    assert!(["rad", "mrad", "µrad", "nrad"].contains(&unit(&orientation.2).as_str()), "{}", orientation.2);
    // One above the other, each its own axis: at least 250 px apart.
    assert!((orientation.1 - position.1).abs() > 250.0, "{position:?} {orientation:?}");
    assert!(!svg.contains(">\nerror\n<"), "a single axis called `error`");
    // The cabinet's errors span decades: log ticks, a decade apart.
    for decade in ["0.01", "0.1", "1"] {
        assert!(t.iter().filter(|(_, _, s)| s == decade).count() >= 2, "no tick {decade} on both panels");
    }
    assert!(t.iter().any(|(_, _, s)| s == "E2") && t.iter().any(|(_, _, s)| s == "E3"));
}

#[test]
fn legends_are_beside_the_data_and_every_colour_stands_out_on_white() {
    for file in ["joints.svg", "torque.svg", "tracking.svg", "manipulability.svg", "clearance.svg"] {
        let svg = read(file);
        let edge = plot_right_edge(&svg);
        let t = texts(&svg);
        let labels: Vec<_> = t
            .iter()
            .filter(|(_, _, s)| {
                (s.starts_with('j') && s[1..].parse::<u32>().is_ok()) || s == "E2" || s == "E3" || s == "closest pair"
            })
            .collect();
        assert!(!labels.is_empty(), "{file}: no legend labels");
        for (x, _, s) in &labels {
            assert!(*x > edge, "{file}: legend label {s} at x = {x}, inside the plots (right edge {edge})");
        }
        for (stroke, _, points) in polylines(&svg) {
            if stroke == "#000000" {
                continue;
            }
            assert!(contrast(&stroke) >= 3.0, "{file}: {stroke} has contrast {:.2} on white", contrast(&stroke));
            // A curve lies wholly in the plots or wholly in the legend.
            let inside = points.iter().filter(|p| p.0 <= edge).count();
            assert!(inside == 0 || inside == points.len(), "{file}: a {stroke} line crosses into the legend");
        }
        for pale in ["#FFFAC8", "#AAFFC3", "#E6BEFF", "#FABEBE"] {
            assert!(!svg.to_uppercase().contains(pale), "{file} uses {pale}");
        }
        // Ticks: no `-0`, no `0.0e0`.
        for (_, _, s) in &t {
            let negative_zero = s.starts_with("-0") && s[1..].chars().all(|c| c == '0' || c == '.');
            assert!(!negative_zero && !s.contains("e0"), "{file}: tick `{s}`");
        }
    }
}

#[test]
fn every_joint_has_a_legend_entry_grouped_per_branch_and_torques_have_units() {
    let joints = texts(&read("joints.svg"));
    let names: Vec<&str> = joints.iter().map(|t| t.2.as_str()).collect();
    for j in 0..16 {
        assert!(names.contains(&format!("j{j}").as_str()), "joints.svg: no j{j}");
    }
    for heading in ["shared (trunk)", "moves E2 alone", "moves E3 alone", "lower limit (0)", "upper limit (1)"] {
        assert!(names.contains(&heading), "joints.svg: no `{heading}`");
    }
    // E2's branch is listed together: j6..j10 follow its heading.
    let at = names.iter().position(|s| *s == "moves E2 alone").unwrap();
    assert_eq!(names[at + 1..at + 6], ["j6", "j7", "j8", "j9", "j10"]);
    let torque = texts(&read("torque.svg"));
    let descs: Vec<&str> =
        torque.iter().map(|t| t.2.as_str()).filter(|s| s.starts_with("torque (") || s.starts_with("force (")).collect();
    assert_eq!(descs.len(), 2, "{descs:?}");
    assert!(descs[0].ends_with("N·m)") && descs[1].ends_with("N)") && !descs[1].ends_with("·m)"), "{descs:?}");
    assert!(!read("torque.svg").contains("N·m or N"));
}

#[test]
fn the_safety_distance_is_in_the_clearance_legend() {
    let svg = read("clearance.svg");
    let t = texts(&svg);
    let edge = plot_right_edge(&svg);
    // problems/cabinet.toml: safety = 0.03 m.
    let safety = t.iter().find(|(_, _, s)| s.starts_with("safety distance")).expect("no safety entry");
    assert_eq!(safety.2, "safety distance d_s = 30 mm");
    assert!(safety.0 > edge);
    assert!(t.iter().any(|(_, _, s)| s == "clearance (mm)"));
}

#[test]
fn the_snapshots_have_axes_in_metres_and_label_the_end_effectors_targets_and_obstacles() {
    let t = texts(&read("snapshots.svg"));
    let count = |s: &str| t.iter().filter(|x| x.2 == s).count();
    // Every panel (18) names its end effectors; the first row the targets and obstacles.
    assert_eq!((count("E2"), count("E3")), (18, 18));
    assert_eq!((count("E2 target"), count("E3 target")), (3, 3));
    assert_eq!((count("cabinet"), count("bolt panel")), (3, 3));
    // Six rows of three views: y–z, x–z, x–y.
    assert_eq!((count("x (m)"), count("y (m)"), count("z (m)")), (12, 12, 12));
    assert!(count("0.5") >= 18 && count("1.0") >= 18, "no ticks in metres");
}

/// The distance from `p` to the segment `a`–`b`.
fn to_segment(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx * dx + dy * dy;
    let u = if len > 0.0 { (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len).clamp(0.0, 1.0) } else { 0.0 };
    ((p.0 - a.0 - u * dx).powi(2) + (p.1 - a.1 - u * dy).powi(2)).sqrt()
}

#[test]
fn the_snapshots_draw_the_robot_in_one_piece() {
    // The links are the 3 px lines below the key; in each of the 18 panels they
    // must form one connected drawing (an end within 2 px of another line).
    let links: Vec<[(f64, f64); 2]> = polylines(&read("snapshots.svg"))
        .into_iter()
        .filter(|(_, width, points)| *width == 3.0 && points.len() == 2 && points[0].1 > 56.0)
        .map(|(_, _, p)| [p[0], p[1]])
        .collect();
    let mut parent: Vec<usize> = (0..links.len()).collect();
    fn find(parent: &mut [usize], i: usize) -> usize {
        if parent[i] != i {
            let root = find(parent, parent[i]);
            parent[i] = root;
        }
        parent[i]
    }
    for i in 0..links.len() {
        for j in 0..links.len() {
            let touches = links[i].iter().any(|&p| to_segment(p, links[j][0], links[j][1]) <= 2.0);
            if i != j && touches {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                parent[a] = b;
            }
        }
    }
    let mut roots: Vec<usize> = (0..links.len()).map(|i| find(&mut parent, i)).collect();
    roots.sort();
    roots.dedup();
    assert!(links.len() >= 18 * 16, "{} link lines", links.len());
    assert_eq!(roots.len(), 18, "the links fall into {} pieces over 18 panels", roots.len());
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn every_link_of_the_animation_starts_where_a_link_of_its_parent_joint_ends() {
    let d = animation_data(cabinet_dir());
    let links = d["links"].as_array().unwrap();
    // The central body (j5's link) reaches the first joints of branches 2 and
    // 3 by capsules of its own, so no rod is drawn.
    let names: Vec<&str> = links.iter().map(|l| l["name"].as_str().unwrap()).collect();
    assert!(names.contains(&"link j5[1]") && names.contains(&"link j5[2]"), "{names:?}");
    assert!(!names.iter().any(|n| n.starts_with("j5 →")), "{names:?}");
    let frames = d["t"].as_array().unwrap().len();
    for l in links {
        let Some(parent) = l["parent"].as_str() else { continue };
        for k in (0..frames).step_by(25) {
            let first = &numbers(&l["frames"][k])[..3];
            let ends: Vec<Vec<f64>> = links
                .iter()
                // A link's later bodies may start where its first ends.
                .filter(|p| p["joint"] == parent || (p["joint"] == l["joint"] && p["name"] != l["name"]))
                .flat_map(|p| numbers(&p["frames"][k]).chunks(3).map(<[f64]>::to_vec).collect::<Vec<_>>())
                .collect();
            let gap = ends
                .iter()
                .map(|e| e.iter().zip(first).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt())
                .fold(f64::INFINITY, f64::min);
            // Positions are to the millimetre.
            assert!(
                gap <= 2e-3,
                "{} at frame {k}: {gap} m from the nearest end of {parent}'s or its own links",
                l["name"]
            );
        }
    }
}

#[test]
fn trident_plot_redraws_the_plots_of_a_run_folder_as_the_run_drew_them() {
    let dir = std::env::temp_dir().join(format!("trident-figures-plot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let files = [
        "joints.svg",
        "tracking.svg",
        "manipulability.svg",
        "torque.svg",
        "clearance.svg",
        "snapshots.svg",
        "animation.html",
    ];
    for f in files.iter().chain(&["trajectory.csv", "summary.json"]) {
        std::fs::copy(cabinet_dir().join(f), dir.join(f)).unwrap();
    }
    // Spoil the copies: trident plot must write every one afresh.
    for f in files {
        std::fs::write(dir.join(f), "stale").unwrap();
    }
    let o = trident_at(Path::new(env!("CARGO_MANIFEST_DIR")), &["plot", dir.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    for f in files {
        assert!(read(f) == std::fs::read_to_string(dir.join(f)).unwrap(), "{f} differs from the run's");
        assert!(o.stdout.contains(f));
    }
    // Without a summary naming the problem, --problem gives it; without either it says so.
    std::fs::remove_file(dir.join("summary.json")).unwrap();
    let o = trident(&["plot", dir.to_str().unwrap()]);
    assert_eq!(o.code, 2);
    assert!(o.stderr.contains("summary.json"));
    let problem = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/cabinet.toml");
    let o = trident(&["plot", dir.to_str().unwrap(), "--problem", problem]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(read("tracking.svg") == std::fs::read_to_string(dir.join("tracking.svg")).unwrap());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn trident_plot_redraws_the_snapshots_of_a_walk_whose_base_moves() {
    // The base pose and the targets come back from the CSV's rotation
    // vectors, and targets are absent while a frame is the base.
    let dir = std::env::temp_dir().join(format!("trident-figures-walk-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = trident_at(root, &["run", "problems/walk.toml", "--out", dir.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    let drawn = ["snapshots.svg", "animation.html"].map(|f| std::fs::read_to_string(dir.join(f)).unwrap());
    for f in ["snapshots.svg", "animation.html"] {
        std::fs::write(dir.join(f), "stale").unwrap();
    }
    let o = trident_at(root, &["plot", dir.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(std::fs::read_to_string(dir.join("snapshots.svg")).unwrap() == drawn[0], "the snapshots differ");
    assert!(std::fs::read_to_string(dir.join("animation.html")).unwrap() == drawn[1], "the animation differs");
    let header = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let header = header.lines().next().unwrap();
    assert!(header.contains(",target_x_E1,") && header.contains(",target_rz_E2,"), "{header}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn trident_plot_redraws_an_animation_with_the_words_of_its_degraded_steps() {
    // The faults' run degrades at a few steps; the page shows their status in
    // full, which the CSV keeps only as words.
    let dir = run_into("problems/cabinet_faults.toml", "-faults");
    let page = std::fs::read_to_string(dir.join("animation.html")).unwrap();
    let status = animation_data(&dir)["status"].as_array().unwrap().clone();
    let degraded: Vec<&str> = status.iter().filter_map(Value::as_str).filter(|s| s.starts_with("degraded:")).collect();
    assert!(!degraded.is_empty() && degraded.iter().all(|s| s.contains("level 1")), "{degraded:?}");
    std::fs::write(dir.join("animation.html"), "stale").unwrap();
    let o = trident_at(Path::new(env!("CARGO_MANIFEST_DIR")), &["plot", dir.to_str().unwrap()]);
    assert_eq!(o.code, 0, "{}", o.stderr);
    assert!(o.stdout.contains("animation.html"), "{}", o.stdout);
    assert!(std::fs::read_to_string(dir.join("animation.html")).unwrap() == page, "the animation differs");
    // A status the CSV cannot have written is refused, naming the row.
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let spoiled = csv.replacen(",solved,,", ",sorted,,", 1);
    assert_ne!(spoiled, csv);
    std::fs::write(dir.join("trajectory.csv"), spoiled).unwrap();
    let o = trident_at(Path::new(env!("CARGO_MANIFEST_DIR")), &["plot", dir.to_str().unwrap()]);
    assert_eq!(o.code, 2, "{}", o.stdout);
    assert!(o.stderr.contains("row 2: `sorted` is not a status"), "{}", o.stderr);
    std::fs::remove_dir_all(&dir).ok();
}

/// The JSON blob of the animation page in `dir`.
fn animation_data(dir: &Path) -> Value {
    let html = std::fs::read_to_string(dir.join("animation.html")).unwrap();
    let open = "<script type=\"application/json\" id=\"run\">";
    let start = html.find(open).unwrap() + open.len();
    serde_json::from_str(&html[start..start + html[start..].find("</script>").unwrap()]).unwrap()
}

#[test]
fn the_links_reach_every_end_effector_even_of_a_urdf_robot_with_few_collision_shapes() {
    // The dual arm's URDF has one collision primitive, the torso's: its
    // drawing is that and the rods, from the torso to both tools.
    let dir = run_into("tests/urdf/dual_arm.toml", "-urdf");
    for (name, d) in [("dual arm", animation_data(&dir)), ("cabinet", animation_data(cabinet_dir()))] {
        let links = d["links"].as_array().unwrap();
        assert!(!links.is_empty(), "{name}: no links");
        for e in d["effectors"].as_array().unwrap() {
            for k in (0..d["t"].as_array().unwrap().len()).step_by(10) {
                let at = numbers(&e["actual"][k]);
                let gap = links
                    .iter()
                    .flat_map(|l| numbers(&l["frames"][k]).chunks(3).map(<[f64]>::to_vec).collect::<Vec<_>>())
                    .map(|p| p.iter().zip(&at).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt())
                    .fold(f64::INFINITY, f64::min);
                assert!(gap <= 2e-3, "{name}: {} at frame {k} is {gap} m from the nearest link end", e["name"]);
            }
        }
    }
    std::fs::remove_dir_all(&dir).ok();
}
