//! `animation.html`: a self-contained page whose data is complete and `null`
//! where a number is not finite, written by `trident run`, and loading and
//! drawing its first frame in a real headless browser.

#![cfg(feature = "cli")]

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use serde_json::Value;
use trident::experiment::{animation, prepare, run_scenario, RunLog};
use trident::geometry::Body;
use trident::geometry::Shape;
use trident::{load_problem, solve_pose, IkSettings, IkStatus, Problem, ResolvedRateSettings, Unified};

/// Tricky on purpose: the page must neither end its script early nor run it.
const SPHERE_NAME: &str = "</script><script>window.bad = 1</script>";

/// The paper's cabinet task (20 s at 100 Hz) played by the unified
/// pseudo-inverse (quick), among the file's two boxes, a sphere and a capsule.
fn cabinet_run() -> (Problem, RunLog) {
    let mut p = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/cabinet.toml")).unwrap();
    let start = solve_pose(&p.model, &p.start.pose_targets(), p.start.seed.as_ref().unwrap(), &IkSettings::default());
    assert_eq!(start.status, IkStatus::Converged);
    p.world.bodies.push(Body {
        name: SPHERE_NAME.into(),
        joint: None,
        shape: Shape::Sphere { center: Vector3::new(0.5, -0.5, 0.3), radius: 0.1 },
    });
    p.world.bodies.push(Body {
        name: "pipe".into(),
        joint: None,
        shape: Shape::Capsule { a: Vector3::new(-0.5, -0.5, 0.2), b: Vector3::new(-0.5, 0.5, 0.2), radius: 0.04 },
    });
    let scenario = p.scenario.as_ref().unwrap();
    let frames: Vec<_> = scenario.trajectories.iter().map(|&(f, _)| f).collect();
    let mut resolver = Unified::new(&p.model, &frames, ResolvedRateSettings::default());
    let log = run_scenario(&p.model, scenario, &p.world, &mut resolver, &start.q);
    (p, log)
}

/// `problems/walk.toml`: after its first switch no longer on its first base,
/// and each frame without a target while it is the base.
fn walk_run() -> (Problem, RunLog) {
    let p = load_problem(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/walk.toml")).unwrap();
    let log = prepare(&p, None).unwrap().play(&p, &mut |_, _| {});
    (p, log)
}

fn page(p: &Problem, log: &RunLog) -> String {
    animation(&p.model, log, &p.world)
}

/// The JSON blob of a page.
fn data(html: &str) -> Value {
    let open = "<script type=\"application/json\" id=\"run\">";
    let start = html.find(open).expect("the page has its data") + open.len();
    let end = start + html[start..].find("</script>").unwrap();
    serde_json::from_str(&html[start..end]).expect("the data is JSON")
}

fn numbers(v: &Value) -> Vec<Option<f64>> {
    v.as_array().unwrap().iter().map(Value::as_f64).collect()
}

fn close(a: &[Option<f64>], b: &[Option<f64>], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x.unwrap() - y.unwrap()).abs() <= tol)
}

#[test]
fn the_page_is_self_contained_and_its_data_complete() {
    let (p, log) = cabinet_run();
    let html = page(&p, &log);
    // Nothing fetched at view time: no URLs, stylesheets, scripts or requests from elsewhere.
    for needle in ["http://", "https://", "//cdn", "<link", " src=", "url(", "@import", "fetch(", "XMLHttpRequest"] {
        assert!(!html.contains(needle), "the page contains `{needle}`");
    }
    let d = data(&html);
    // 20 s at 25 frames a second, both ends included.
    let t = numbers(&d["t"]);
    assert_eq!((t.len(), t[0], t[500]), (501, Some(0.0), Some(20.0)));
    assert_eq!(
        (d["robot"].as_str(), d["resolver"].as_str(), d["steps"].as_u64()),
        (Some("trinal16"), Some("unified"), Some(2001))
    );
    let links = d["links"].as_array().unwrap();
    // The 18 link capsules (three on the central body, which reach the first
    // joints of branches 2 and 3), then the rod that joins the guide track's
    // carriage to j1's link, whose capsule starts on the carriage's surface.
    assert_eq!(p.world.bodies.iter().filter(|b| b.joint.is_some()).count(), 18);
    let rods: Vec<_> = links[18..].iter().map(|l| l["name"].as_str().unwrap()).collect();
    assert_eq!(rods, ["j0 → j1"]);
    for l in links {
        assert_eq!(
            (l["kind"].as_str(), l["frames"].as_array().unwrap().len()),
            (Some("capsule"), 501),
            "{}",
            l["name"]
        );
        assert!(l["frames"]
            .as_array()
            .unwrap()
            .iter()
            .all(|f| numbers(f).iter().all(Option::is_some) && f.as_array().unwrap().len() == 6));
    }
    // The guide track serves both end effectors, E2's wrist only E2 (effector 0), E3's only E3.
    let group = |name: &str| links.iter().find(|l| l["name"] == name).unwrap()["group"].as_i64();
    assert_eq!((group("link j0"), group("link j9"), group("link j14")), (Some(-1), Some(0), Some(1)));
    let obstacles = d["obstacles"].as_array().unwrap();
    let kinds: Vec<_> =
        obstacles.iter().map(|o| (o["kind"].as_str().unwrap(), o["points"].as_array().unwrap().len())).collect();
    assert_eq!(kinds, [("box", 24), ("box", 24), ("sphere", 6), ("capsule", 6)]);
    assert_eq!(obstacles[2]["name"], SPHERE_NAME);
    let effectors = d["effectors"].as_array().unwrap();
    assert_eq!(effectors.iter().map(|e| e["name"].as_str().unwrap()).collect::<Vec<_>>(), ["E2", "E3"]);
    for e in effectors {
        for (key, len) in [("target", 12), ("actual", 3)] {
            assert!(e[key].as_array().unwrap().iter().all(|f| f.as_array().unwrap().len() == len), "{key}");
        }
        for key in ["position_error", "orientation_error", "manipulability"] {
            assert_eq!(numbers(&e[key]).len(), 501, "{key}");
        }
        // The run starts on its targets, and the target's rotation columns are unit vectors.
        let target0 = numbers(&e["target"][0]);
        assert!(close(&numbers(&e["actual"][0]), &target0[..3], 1e-3), "{}", e["name"]);
        assert!(target0[3..].chunks(3).all(|c| (c.iter().map(|x| x.unwrap().powi(2)).sum::<f64>() - 1.0).abs() < 1e-2));
    }
    // E2's tool capsule ends at E2, in every frame: links and paths are in one frame of reference.
    let tool = links.iter().find(|l| l["name"] == "link j10").unwrap();
    for k in 0..501 {
        let b = numbers(&tool["frames"][k]);
        assert!(close(&b[3..], &numbers(&effectors[0]["actual"][k]), 2e-3), "frame {k}");
    }
    let status = d["status"].as_array().unwrap();
    assert_eq!((status.len(), numbers(&d["min_clearance"]).len()), (501, 501));
    assert!(status
        .iter()
        .all(|s| ["solved", "degraded", "failed"].contains(&s.as_str().unwrap().split(':').next().unwrap())));
}

/// The run with the first step's configuration, some errors and every
/// clearance not finite: what a broken resolver could leave behind.
fn broken_run() -> (Problem, RunLog) {
    let (p, mut log) = cabinet_run();
    log.steps[0].q.iter_mut().for_each(|q| *q = f64::NAN);
    log.steps[0].position_error[0] = f64::NAN;
    log.steps[8].manipulability[1] = f64::INFINITY;
    log.steps.iter_mut().for_each(|s| s.min_clearance = f64::INFINITY);
    (p, log)
}

#[test]
fn numbers_that_are_not_finite_become_null() {
    let (p, log) = broken_run();
    let d = data(&page(&p, &log));
    for l in d["links"].as_array().unwrap() {
        assert!(
            numbers(&l["frames"][0]).iter().all(Option::is_none)
                && numbers(&l["frames"][1]).iter().all(Option::is_some)
        );
    }
    let e = &d["effectors"];
    assert!(numbers(&e[0]["actual"][0]).iter().all(Option::is_none));
    assert_eq!((numbers(&e[0]["position_error"])[0], numbers(&e[1]["position_error"])[0].is_some()), (None, true));
    assert_eq!(numbers(&e[1]["manipulability"])[2], None);
    assert!(numbers(&d["min_clearance"]).iter().all(Option::is_none));
}

/// A browser on PATH: Debian's chromium, or another Chromium.
fn browser() -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    ["chromium", "chromium-browser", "google-chrome", "google-chrome-stable"]
        .iter()
        .flat_map(|name| std::env::split_paths(&path).map(move |dir| dir.join(name)))
        .find(|p| p.is_file())
}

/// The `<body …>` tag of `page` after the browser has run its scripts.
fn body_after_load(browser: &Path, page: &Path, dir: &Path) -> String {
    std::fs::create_dir_all(dir).unwrap();
    let stderr = std::fs::File::create(dir.join("stderr.txt")).unwrap();
    let mut child = Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--virtual-time-budget=5000"])
        .arg(format!("--user-data-dir={}", dir.join("profile").display()))
        .arg("--dump-dom")
        .arg(format!("file://{}", page.display()))
        .stdout(Stdio::piped())
        .stderr(stderr)
        .spawn()
        .unwrap();
    // Read while it runs: the DOM is larger than a pipe holds.
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        stdout.read_to_string(&mut s).map(|_| s)
    });
    let deadline = Instant::now() + Duration::from_secs(120);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() > deadline {
            child.kill().ok();
            panic!("{} did not finish within 120 s", browser.display());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let dom = reader.join().unwrap().unwrap();
    let log = std::fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default();
    let start = dom.find("<body").unwrap_or_else(|| panic!("no <body> in the DOM; the browser said:\n{log}"));
    dom[start..start + dom[start..].find('>').unwrap()].to_string()
}

#[test]
fn the_page_loads_and_draws_its_first_frame_in_a_headless_browser() {
    let Some(browser) = browser() else {
        // CI installs chromium (.ci/run), so there a missing browser is a failure.
        assert!(
            std::env::var_os("CI").is_none(),
            "CI is set but no chromium, chromium-browser or google-chrome is on PATH"
        );
        eprintln!("notice: no chromium on PATH; the browser test is skipped (set CI=1 to make this a failure)");
        return;
    };
    let dir = std::env::temp_dir().join(format!("trident-animation-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (p, log) = cabinet_run();
    let (q, broken) = broken_run();
    let (w, walk) = walk_run();
    // The broken run's first frame has no links to draw, and the walk's frames
    // have targets only some of the time; each page must still come up. The
    // links drawn: the capsules, three of them on the central body, and (on
    // the trinal16) the rod from its track to j1.
    let pages = [("run", page(&p, &log), "19"), ("broken", page(&q, &broken), "0"), ("walk", page(&w, &walk), "17")];
    for (name, html, links) in pages {
        let file = dir.join(format!("{name}.html"));
        std::fs::write(&file, html).unwrap();
        let body = body_after_load(&browser, &file, &dir.join(name));
        assert!(!body.contains("data-errors"), "{name}: script errors: {body}");
        assert!(body.contains("data-first-frame=\"drawn\""), "{name}: no first frame: {body}");
        assert!(body.contains(&format!("data-links-drawn=\"{links}\"")), "{name}: {body}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn trident_run_writes_the_animation() {
    let dir = std::env::temp_dir().join(format!("trident-animation-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let problem = dir.join("problem.toml");
    let scenario = r#"
[scenario]
dt = 0.01

[[scenario.frame]]
frame = "E2"
segments = [{ motion = "line", by = [0.05, 0.0, 0.0], duration = 1.8 }]
"#;
    std::fs::write(&problem, format!("{}\n{scenario}", include_str!("../problems/trinal16.toml"))).unwrap();
    let out = dir.join("out");
    let o = Command::new(env!("CARGO_BIN_EXE_trident"))
        .args(["run", problem.to_str().unwrap(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = data(&std::fs::read_to_string(out.join("animation.html")).unwrap());
    // 181 steps: every fourth, and the last.
    assert_eq!(
        (numbers(&d["t"]).len(), d["effectors"].as_array().unwrap().len(), d["resolver"].as_str()),
        (46, 1, Some("qp"))
    );
    std::fs::remove_dir_all(&dir).ok();
}
