//! Problem-file validation: every refused file gives `FILE:LINE:COLUMN: FIELD: message`
//! with the line and field of the mistake, and a message that says what is wrong.
//!
//! Most cases are one edit of the bundled `problems/trinal16.toml`; the expected line is
//! found in the edited text, so the tests survive edits elsewhere in the file.

#![cfg(feature = "problem")]

mod common;

use std::path::Path;

use common::seed_robot_at_start;
use trident::{
    load_problem, parse_problem, JointId, JointKind, Model, Problem, ProblemError, QpResolver, QpSettings, Resolver,
    State, Status, Twist,
};

const TRINAL16: &str = include_str!("../problems/trinal16.toml");

/// A small valid robot: one revolute joint `a` about z on branch `b`.
const ONE_JOINT: &str = r#"[robot]
name = "t"

[[robot.branch]]
name = "b"

[[robot.branch.joint]]
name = "a"
kind = "revolute"
twist = [0, 0, 0, 0, 0, 1]
lower = -1
upper = 1
velocity = 1
"#;

/// One more joint for [`ONE_JOINT`]'s branch, with `extra` lines after its name.
fn another_joint(name: &str, extra: &str) -> String {
    format!(
        "\n[[robot.branch.joint]]\nname = \"{name}\"\n{extra}\
         kind = \"revolute\"\ntwist = [0, 0, 0, 0, 0, 1]\nlower = -1\nupper = 1\nvelocity = 1\n"
    )
}

/// Joint `a` of [`ONE_JOINT`], to find its lines.
const A: &str = "name = \"a\"";

fn parse(src: &str) -> Result<Problem, ProblemError> {
    parse_problem(src, Path::new("x.toml"))
}

/// The parts of an `Invalid` error.
#[derive(Debug)]
struct Located {
    line: usize,
    column: usize,
    field: String,
    message: String,
    /// The error as displayed.
    shown: String,
}

/// The error `src` must be refused with; also checks its one-line display format.
#[track_caller]
fn refused(src: &str) -> Located {
    match parse(src) {
        Ok(_) => panic!("the problem was accepted:\n{src}"),
        Err(e @ (ProblemError::Io { .. } | ProblemError::Urdf(_) | ProblemError::Mjcf(_))) => {
            panic!("expected a located error, got {e}")
        }
        Err(ref e @ ProblemError::Invalid { ref file, line, column, ref field, ref message }) => {
            assert_eq!(file, "x.toml");
            assert!(line >= 1 && column >= 1, "{e}");
            if !message.contains('\n') {
                assert_eq!(e.to_string(), format!("x.toml:{line}:{column}: {field}: {message}"));
            }
            assert!(!e.to_string().contains('\n'), "the error spans several lines: {e}");
            Located { line, column, field: field.clone(), message: message.clone(), shown: e.to_string() }
        }
    }
}

/// Checks the line, the field path and that the message holds each of `words`.
#[track_caller]
fn assert_refused(src: &str, line: usize, field: &str, words: &[&str]) -> Located {
    let e = refused(src);
    assert_eq!((e.line, e.field.as_str()), (line, field), "wrong place: {e:?}");
    assert_message(&e, words);
    e
}

#[track_caller]
fn assert_message(e: &Located, words: &[&str]) {
    for w in words {
        assert!(e.message.contains(w), "message {:?} lacks {w:?}", e.message);
    }
}

/// `src` with the first `from` after `anchor` replaced by `to`.
#[track_caller]
fn edit_after(src: &str, anchor: &str, from: &str, to: &str) -> String {
    let a = src.find(anchor).unwrap_or_else(|| panic!("no {anchor:?} in the text"));
    let at = a + src[a..].find(from).unwrap_or_else(|| panic!("no {from:?} after {anchor:?}"));
    format!("{}{to}{}", &src[..at], &src[at + from.len()..])
}

/// `src` with its only `from` replaced by `to`.
#[track_caller]
fn edit(src: &str, from: &str, to: &str) -> String {
    assert_eq!(src.matches(from).count(), 1, "{from:?} is not unique");
    src.replacen(from, to, 1)
}

/// The 1-based line of the first occurrence of `needle`.
#[track_caller]
fn line_of(src: &str, needle: &str) -> usize {
    let at = src.find(needle).unwrap_or_else(|| panic!("no {needle:?} in the text"));
    src[..at].matches('\n').count() + 1
}

/// The line of the `[[...]]` header of the table that holds `needle`.
#[track_caller]
fn table_line(src: &str, needle: &str) -> usize {
    let line = line_of(src, needle);
    let lines: Vec<&str> = src.lines().collect();
    (1..=line).rev().find(|&l| lines[l - 1].trim_start().starts_with("[[")).expect("no table header above")
}

/// The line where `key` is written in the table that holds `needle`.
#[track_caller]
fn key_line(src: &str, needle: &str, key: &str) -> usize {
    let header = table_line(src, needle);
    let lines: Vec<&str> = src.lines().collect();
    (header + 1..=lines.len())
        .take_while(|&l| !lines[l - 1].trim_start().starts_with('['))
        .find(|&l| lines[l - 1].trim_start().strip_prefix(key).is_some_and(|r| r.trim_start().starts_with('=')))
        .unwrap_or_else(|| panic!("no `{key} =` in the table of {needle:?}"))
}

// --- the bundled file ------------------------------------------------------------------------------------------------

#[test]
fn bundled_file_loads_with_its_branches_frames_and_the_design_twists() {
    let p = parse(TRINAL16).expect("problems/trinal16.toml loads");
    let m = &p.model;
    assert_eq!(m.nq(), 16);
    assert_eq!(m.frame_names(), ["W2", "E2", "W3", "E3"]);

    let branches: Vec<(&str, Vec<JointId>)> = p.branches.iter().map(|b| (b.name.as_str(), b.joints.clone())).collect();
    let ids = |r: std::ops::Range<usize>| r.map(JointId::new).collect();
    let expected: Vec<(&str, Vec<JointId>)> =
        vec![("trunk", ids(0..6)), ("branch2", ids(6..11)), ("branch3", ids(11..16))];
    assert_eq!(branches, expected);

    // The reconstruction of the paper's twist table: (v, ω) per joint.
    #[rustfmt::skip]
    let table: [[f64; 6]; 16] = [
        [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        [0.0, 0.2, 0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
        [-0.59, 0.0, 0.0, 0.0, 1.0, 0.0],
        [0.0, 0.83, 0.1, 1.0, 0.0, 0.0],
        [0.0, 1.21, 0.1, 1.0, 0.0, 0.0],
        [-1.45, 0.0, 0.0, 0.0, 1.0, 0.0],
        [-0.2, 0.0, 0.0, 0.0, 0.0, 1.0],
        [0.0, 1.84, 0.2, 1.0, 0.0, 0.0],
        [-0.2, 0.0, 0.0, 0.0, 0.0, 1.0],
        [0.0, 1.02, 0.43, 1.0, 0.0, 0.0],
        [-0.67, 0.0, 0.0, 0.0, 0.0, 1.0],
        [0.92, 0.0, 0.0, 0.0, 0.0, -1.0],
        [-1.06, 0.0, 0.0, 0.0, 1.0, 0.0],
        [0.92, 0.0, 0.0, 0.0, 0.0, -1.0],
    ];
    for (j, (joint, xi)) in m.joints().iter().zip(table).enumerate() {
        assert_eq!(joint.name, format!("j{j}"));
        assert_eq!(joint.twist, Twist::from_row_slice(&xi), "twist of {}", joint.name);
        let kind = if j == 0 { JointKind::Prismatic } else { JointKind::Revolute };
        assert_eq!(joint.kind, kind, "kind of {}", joint.name);
    }

    let seed = p.start.seed.as_ref().expect("the file has a seed");
    assert_eq!(seed.len(), 16);
    let posed: Vec<&str> = p.start.poses.iter().map(|&(f, _)| m.frame(f).name.as_str()).collect();
    assert_eq!(posed, ["E2", "E3"]);
}

#[test]
fn small_hand_written_problem_loads() {
    let p = parse(ONE_JOINT).expect("loads");
    assert_eq!(p.model.nq(), 1);
    assert!(p.model.frames().is_empty());
    assert!(p.start.seed.is_none() && p.start.poses.is_empty());
}

// --- unknown keys ----------------------------------------------------------------------------------------------------

#[test]
fn unknown_key_in_robot() {
    let src = edit(TRINAL16, "name = \"trinal16\"\n", "name = \"trinal16\"\ncolour = \"red\"\n");
    assert_refused(&src, line_of(&src, "colour"), "robot.colour", &["unknown field `colour`", "`gravity`"]);
}

#[test]
fn unknown_key_in_branch() {
    let src = edit(TRINAL16, "name = \"branch2\"\n", "name = \"branch2\"\ncolour = 1\n");
    assert_refused(&src, line_of(&src, "colour"), "robot.branch[1].colour", &["unknown field `colour`", "`parent`"]);
}

#[test]
fn unknown_key_in_joint() {
    let src = edit(TRINAL16, "name = \"j3\"\n", "name = \"j3\"\ncolour = 1\n");
    // The path holds no trace of `toml::Spanned`, which wraps each joint.
    assert_refused(
        &src,
        line_of(&src, "colour"),
        "robot.branch[0].joint[3].colour",
        &["unknown field `colour`", "`velocity`"],
    );
}

#[test]
fn unknown_key_in_frame() {
    let src = edit(TRINAL16, "name = \"E2\"\n", "name = \"E2\"\ncolour = 1\n");
    assert_refused(&src, line_of(&src, "colour"), "robot.frame[1].colour", &["unknown field `colour`", "`rotation`"]);
}

#[test]
fn unknown_key_in_start() {
    let src = edit(TRINAL16, "[start]\n", "[start]\ncolour = 1\n");
    assert_refused(&src, line_of(&src, "colour"), "start.colour", &["unknown field `colour`", "`seed`", "`pose`"]);
}

// --- types and required fields ---------------------------------------------------------------------------------------

#[test]
fn string_where_a_number_goes_in_robot() {
    let src = edit(TRINAL16, "gravity = [0.0, 0.0, 0.0]", "gravity = \"down\"");
    assert_refused(&src, line_of(&src, "gravity ="), "robot.gravity", &["invalid type", "string \"down\""]);
}

#[test]
fn string_where_a_number_goes_in_joint() {
    let src = edit_after(TRINAL16, "name = \"j1\"", "velocity = 0.6", "velocity = \"fast\"");
    let e = refused(&src);
    assert_eq!((e.line, e.column), (line_of(&src, "\"fast\""), "velocity = ".len() + 1));
    assert_message(&e, &["invalid type: string \"fast\", expected f64"]);
    assert_eq!(e.field, "robot.branch[0].joint[1].velocity");
}

#[test]
fn string_where_a_number_goes_in_seed() {
    let src = format!("{ONE_JOINT}\n[start]\nseed = \"zero\"\n");
    assert_refused(&src, line_of(&src, "seed"), "start.seed", &["invalid type: string \"zero\""]);
}

#[test]
fn string_among_the_numbers_of_the_seed() {
    let src = format!("{ONE_JOINT}\n[start]\nseed = [\"zero\"]\n");
    assert_refused(&src, line_of(&src, "seed"), "start.seed[0]", &["invalid type: string \"zero\""]);
}

#[test]
fn unknown_joint_kind() {
    let src = edit(ONE_JOINT, "kind = \"revolute\"", "kind = \"spherical\"");
    assert_refused(
        &src,
        line_of(&src, "spherical"),
        "robot.branch[0].joint[0].kind",
        &["unknown variant `spherical`", "`revolute`", "`prismatic`"],
    );
}

#[test]
fn missing_velocity() {
    let src = edit_after(TRINAL16, "name = \"j0\"", "velocity = 0.2\n", "");
    assert_refused(&src, table_line(&src, "name = \"j0\""), "robot.branch[0].joint[0]", &["missing field `velocity`"]);
}

#[test]
fn missing_branch_name() {
    let src = edit(ONE_JOINT, "name = \"b\"\n", "");
    assert_refused(&src, line_of(&src, "[[robot.branch]]"), "robot.branch[0]", &["missing field `name`"]);
}

#[test]
fn missing_robot() {
    assert_refused("[start]\nseed = [0.0]\n", 1, "robot", &["missing", "[robot]", "include"]);
}

// --- joints ----------------------------------------------------------------------------------------------------------
//
// The builder's errors are placed at the line of the key at fault, or at the table's
// `[[robot.branch.joint]]` header when the key is missing.

#[test]
fn lower_above_upper() {
    let src = edit_after(TRINAL16, "name = \"j0\"", "lower = -1.0", "lower = 1.5");
    let line = key_line(&src, "name = \"j0\"", "lower");
    assert_refused(&src, line, "robot.branch[0].joint[0].lower", &["`j0`", "lower limit 1.5 exceeds upper limit 1"]);
}

#[test]
fn zero_velocity_limit() {
    let src = edit(ONE_JOINT, "velocity = 1", "velocity = 0");
    assert_refused(
        &src,
        key_line(&src, A, "velocity"),
        "robot.branch[0].joint[0].velocity",
        &["`a`", "finite and positive", "got 0"],
    );
}

#[test]
fn negative_armature() {
    let src = edit(ONE_JOINT, "velocity = 1", "velocity = 1\narmature = -0.5");
    assert_refused(
        &src,
        key_line(&src, A, "armature"),
        "robot.branch[0].joint[0].armature",
        &["`a`", "armature must be finite and non-negative, got -0.5"],
    );
}

#[test]
fn armature_is_the_joint_s_and_defaults_to_none() {
    let src = edit(ONE_JOINT, "velocity = 1", "velocity = 1\narmature = 0.25");
    let with = parse(&src).unwrap_or_else(|e| panic!("{e}")).model;
    assert_eq!(with.joint(JointId::new(0)).armature, 0.25);
    assert_eq!(parse(ONE_JOINT).unwrap_or_else(|e| panic!("{e}")).model.joint(JointId::new(0)).armature, 0.0);
}

#[test]
fn non_unit_omega() {
    let src = edit_after(TRINAL16, "name = \"j3\"", "twist = [0, 0, 0, 0, 0, 1]", "twist = [0, 0, 0, 0, 0, 2]");
    let line = key_line(&src, "name = \"j3\"", "twist");
    assert_refused(&src, line, "robot.branch[0].joint[3].twist", &["`j3`", "unit length", "|ω| = 2"]);
}

#[test]
fn twist_with_pitch() {
    let src = edit(ONE_JOINT, "twist = [0, 0, 0, 0, 0, 1]", "twist = [0, 0, 0.5, 0, 0, 1]");
    assert_refused(
        &src,
        key_line(&src, A, "twist"),
        "robot.branch[0].joint[0].twist",
        &["`a`", "zero pitch", "ω·v = 0.5"],
    );
}

#[test]
fn prismatic_twist_that_rotates() {
    let src = edit(ONE_JOINT, "kind = \"revolute\"", "kind = \"prismatic\"");
    assert_refused(
        &src,
        key_line(&src, A, "twist"),
        "robot.branch[0].joint[0].twist",
        &["`a`", "prismatic", "|ω| = 1"],
    );
}

#[test]
fn zero_twist() {
    let src = edit(ONE_JOINT, "twist = [0, 0, 0, 0, 0, 1]", "twist = [0, 0, 0, 0, 0, 0]");
    assert_refused(&src, key_line(&src, A, "twist"), "robot.branch[0].joint[0].twist", &["`a`", "zero axis"]);
}

#[test]
fn zero_axis() {
    let src =
        edit_after(TRINAL16, "name = \"j3\"", "twist = [0, 0, 0, 0, 0, 1]", "axis = [0, 0, 0]\npoint = [0, 0, 0.4]");
    let line = key_line(&src, "name = \"j3\"", "axis");
    assert_refused(&src, line, "robot.branch[0].joint[3].axis", &["`j3`", "zero axis"]);
}

#[test]
fn axis_point_not_finite() {
    let src = edit(ONE_JOINT, "twist = [0, 0, 0, 0, 0, 1]", "axis = [0, 0, 1]\npoint = [0, nan, 0]");
    assert_refused(&src, key_line(&src, A, "point"), "robot.branch[0].joint[0].point", &["`a`", "non-finite"]);
}

#[test]
fn upper_limit_not_a_number() {
    let src = edit(ONE_JOINT, "upper = 1", "upper = nan");
    assert_refused(&src, key_line(&src, A, "upper"), "robot.branch[0].joint[0].upper", &["`a`", "non-finite"]);
}

#[test]
fn both_twist_and_axis() {
    let src = edit_after(TRINAL16, "name = \"j3\"", "  # axis through (0, 0, 0.4)", "\naxis = [0, 0, 1]");
    let line = key_line(&src, "name = \"j3\"", "axis");
    assert_refused(&src, line, "robot.branch[0].joint[3].axis", &["either `twist` or `axis`", "not both"]);
}

#[test]
fn neither_twist_nor_axis() {
    let src = edit(ONE_JOINT, "twist = [0, 0, 0, 0, 0, 1]\n", "");
    assert_refused(&src, table_line(&src, A), "robot.branch[0].joint[0].twist", &["missing", "`twist`", "`axis`"]);
}

#[test]
fn revolute_axis_without_point() {
    let src = edit(ONE_JOINT, "twist = [0, 0, 0, 0, 0, 1]", "axis = [0, 0, 1]");
    assert_refused(&src, table_line(&src, A), "robot.branch[0].joint[0].point", &["needs a `point`"]);
}

#[test]
fn unknown_joint_parent() {
    let src = format!("{ONE_JOINT}{}", another_joint("c", "parent = \"zz\"\n"));
    let line = key_line(&src, "name = \"c\"", "parent");
    assert_refused(&src, line, "robot.branch[0].joint[1].parent", &["`c`", "unknown parent `zz`", "joints are a, c"]);
}

#[test]
fn unknown_branch_parent() {
    let src = edit(TRINAL16, "name = \"branch2\"\nparent = \"j5\"", "name = \"branch2\"\nparent = \"j55\"");
    let e = assert_refused(
        &src,
        line_of(&src, "\"j55\""),
        "robot.branch[1].parent",
        &["branch `branch2`", "unknown parent `j55`", "joints are j0, j1"],
    );
    assert_eq!(e.column, 1);
}

#[test]
fn branch_parent_on_a_later_branch() {
    let src = edit(TRINAL16, "name = \"branch2\"\nparent = \"j5\"", "name = \"branch2\"\nparent = \"j12\"");
    assert_refused(
        &src,
        line_of(&src, "\"j12\""),
        "robot.branch[1].parent",
        &["branch `branch2`", "parent `j12` comes after it"],
    );
}

#[test]
fn empty_branch_with_an_unknown_parent() {
    let src = format!("{ONE_JOINT}\n[[robot.branch]]\nname = \"e\"\nparent = \"nope\"\njoint = []\n");
    assert_refused(
        &src,
        line_of(&src, "\"nope\""),
        "robot.branch[1].parent",
        &["branch `e`", "unknown parent `nope`", "joints are a"],
    );
}

#[test]
fn empty_branch_with_a_known_parent_loads() {
    let src = format!("{ONE_JOINT}\n[[robot.branch]]\nname = \"e\"\nparent = \"a\"\njoint = []\n");
    let p = parse(&src).expect("an empty branch is allowed");
    assert_eq!(p.branches[1].name, "e");
    assert!(p.branches[1].joints.is_empty());
}

#[test]
fn parent_after_child() {
    let src = edit(ONE_JOINT, "name = \"a\"\n", "name = \"a\"\nparent = \"c\"\n") + &another_joint("c", "");
    assert_refused(
        &src,
        key_line(&src, A, "parent"),
        "robot.branch[0].joint[0].parent",
        &["`a`", "parent `c` comes after it"],
    );
}

#[test]
fn duplicate_joint_name() {
    // The mistake is the repeated name, not the first one.
    let src = edit(TRINAL16, "name = \"j12\"", "name = \"j11\"");
    let line = key_line(&src, "twist = [-0.67", "name");
    assert_refused(&src, line, "robot.branch[2].joint[1].name", &["`j11`", "used twice"]);
}

#[test]
fn a_name_over_two_lines_is_refused_in_one() {
    // A TOML string may hold a line break; the refusal that quotes it is still one line.
    let src = edit(TRINAL16, "name = \"j11\"", "name = \"j\\n11\"");
    let src = edit(&src, "name = \"j12\"", "name = \"j\\n11\"");
    let line = key_line(&src, "twist = [-0.67", "name");
    let e = assert_refused(&src, line, "robot.branch[2].joint[1].name", &["used twice"]);
    assert!(e.shown.contains("joint `j 11`"), "{}", e.shown);
}

// --- frames ----------------------------------------------------------------------------------------------------------

#[test]
fn unknown_frame_joint() {
    let src = edit(TRINAL16, "joint = \"j7\"", "joint = \"j77\"");
    let line = key_line(&src, "joint = \"j77\"", "joint");
    assert_refused(&src, line, "robot.frame[0].joint", &["`W2`", "unknown joint `j77`", "joints are j0, j1"]);
}

#[test]
fn frame_rotation_not_orthonormal() {
    let src = edit(
        TRINAL16,
        "position = [0.0, -0.2, 2.14]",
        "position = [0.0, -0.2, 2.14]\nrotation = [[1, 0, 0], [0, 2, 0], [0, 0, 1]]",
    );
    let line = key_line(&src, "name = \"E2\"", "rotation");
    assert_refused(&src, line, "robot.frame[1].rotation", &["`E2`", "not orthonormal"]);
}

#[test]
fn frame_rotation_that_reflects() {
    let frame = "[[robot.frame]]\nname = \"F\"\nposition = [0, 0, 0]\nrotation = [[-1, 0, 0], [0, 1, 0], [0, 0, 1]]\n";
    let src = format!("{ONE_JOINT}\n{frame}");
    assert_refused(
        &src,
        key_line(&src, "name = \"F\"", "rotation"),
        "robot.frame[0].rotation",
        &["`F`", "determinant 1"],
    );
}

#[test]
fn frame_position_not_finite() {
    let src = format!("{ONE_JOINT}\n[[robot.frame]]\nname = \"F\"\nposition = [0, inf, 0]\n");
    assert_refused(&src, key_line(&src, "name = \"F\"", "position"), "robot.frame[0].position", &["`F`", "non-finite"]);
}

#[test]
fn frame_named_like_a_joint() {
    let frame = "[[robot.frame]]\nname = \"a\"\njoint = \"a\"\nposition = [0, 0, 0]\n\
                 rotation = [[1, 0, 0], [0, 2, 0], [0, 0, 1]]\n";
    let src = format!("{ONE_JOINT}\n{frame}");
    assert_refused(&src, line_of(&src, "rotation ="), "robot.frame[0].rotation", &["frame `a`", "not orthonormal"]);
}

#[test]
fn joint_named_like_a_frame() {
    // The other way round: a joint's error stays with the joint, even after a frame of its name.
    let frame = "[[robot.frame]]\nname = \"c\"\nposition = [0, 0, 0]\n";
    let src = format!("{ONE_JOINT}{}\n{frame}", another_joint("c", "parent = \"zz\"\n"));
    let line = key_line(&src, "name = \"c\"", "parent");
    assert_refused(&src, line, "robot.branch[0].joint[1].parent", &["joint `c`", "unknown parent `zz`"]);
}

#[test]
fn duplicate_frame_name() {
    let src = edit(TRINAL16, "name = \"W3\"", "name = \"W2\"");
    let line = key_line(&src, "joint = \"j12\"", "name");
    assert_refused(&src, line, "robot.frame[2].name", &["`W2`", "used twice"]);
}

// --- the robot -------------------------------------------------------------------------------------------------------

#[test]
fn gravity_not_finite() {
    for value in ["nan", "inf", "-inf"] {
        let src = edit(TRINAL16, "gravity = [0.0, 0.0, 0.0]", &format!("gravity = [{value}, 0.0, -9.81]"));
        assert_refused(&src, line_of(&src, "gravity ="), "robot.gravity", &["gravity", "non-finite"]);
    }
}

#[test]
fn model_without_joints() {
    let src = "# no joints\n\n[robot]\nname = \"t\"\n\n[[robot.branch]]\nname = \"b\"\njoint = []\n";
    let e = assert_refused(src, line_of(src, "[robot]"), "robot.branch", &["no joints"]);
    assert_eq!(e.column, 1);
    // Nor with the branches written inline, where the `branch` key is blamed.
    let src = "[robot]\nname = \"t\"\nbranch = []\n";
    assert_refused(src, line_of(src, "branch ="), "robot.branch", &["no joints"]);
}

// --- start -----------------------------------------------------------------------------------------------------------

#[test]
fn seed_of_the_wrong_length() {
    let src = edit(TRINAL16, "seed = [0.0, ", "seed = [");
    let e = assert_refused(&src, line_of(&src, "seed ="), "start.seed", &["has 15 numbers", "the model has 16 joints"]);
    assert_eq!(e.column, "seed = ".len() + 1);
}

#[test]
fn seed_not_finite() {
    let src = format!("{ONE_JOINT}\n[start]\nseed = [nan]\n");
    assert_refused(&src, line_of(&src, "seed ="), "start.seed", &["non-finite"]);
}

#[test]
fn start_pose_of_an_unknown_frame() {
    let src = edit(TRINAL16, "pose.E3 =", "pose.E4 =");
    let line = line_of(&src, "pose.E4");
    assert_refused(&src, line, "start.pose.E4", &["unknown frame `E4`", "frames are W2, E2, W3, E3"]);
}

#[test]
fn start_pose_not_orthonormal() {
    let src = edit(TRINAL16, "pose.E3 = [[1.0, 0.0", "pose.E3 = [[1.1, 0.0");
    assert_refused(&src, line_of(&src, "pose.E3"), "start.pose.E3", &["rotation block is not orthonormal"]);
}

#[test]
fn start_pose_with_a_bad_bottom_row() {
    let src = edit(TRINAL16, "0.5, 1.49], [0.0, 0.0, 0.0, 1.0]]", "0.5, 1.49], [0.0, 0.0, 1.0, 1.0]]");
    assert_refused(&src, line_of(&src, "pose.E3"), "start.pose.E3", &["bottom row", "0 0 0 1"]);
    // Off by up to 1e-12 (rounding in a file written by a program) is 0 0 0 1.
    let off =
        |by: &str| edit(TRINAL16, "0.5, 1.49], [0.0, 0.0, 0.0, 1.0]]", &format!("0.5, 1.49], [{by}, 0.0, 0.0, 1.0]]"));
    parse(&off("1e-12")).unwrap();
    let src = off("2e-12");
    assert_refused(&src, line_of(&src, "pose.E3"), "start.pose.E3", &["bottom row"]);
}

// --- TOML syntax -----------------------------------------------------------------------------------------------------

#[test]
fn unterminated_string() {
    let src = edit(TRINAL16, "name = \"j3\"", "name = \"j3");
    assert_refused(&src, line_of(&src, "name = \"j3"), "(document)", &["invalid basic string"]);
}

#[test]
fn unclosed_table_header() {
    let src = edit(TRINAL16, "[start]", "[start");
    assert_refused(&src, line_of(&src, "[start"), "(document)", &["unclosed table"]);
}

#[test]
fn duplicate_key() {
    let src = edit(ONE_JOINT, "name = \"t\"\n", "name = \"t\"\nname = \"u\"\n");
    assert_refused(&src, 3, "(document)", &["duplicate key"]);
}

#[test]
fn columns_count_characters_not_bytes() {
    // Each `ω` is two bytes of UTF-8 but one column.
    let frame = "frame = [{ name = \"ωωω\", position = [0, 0, \"up\"] }]\n";
    let src = edit(ONE_JOINT, "name = \"t\"\n", &format!("name = \"t\"\n{frame}"));
    let e =
        assert_refused(&src, line_of(&src, "\"up\""), "robot.frame[0].position[2]", &["invalid type: string \"up\""]);
    assert_eq!(e.column, frame[..frame.find("\"up\"").unwrap()].chars().count() + 1);
}

#[test]
fn resolver_obstacles_and_clearance_load() {
    let src = format!(
        "{ONE_JOINT}capsule = {{ a = [0, 0, 0], b = [1, 0, 0], radius = 0.05 }}\n\n\
         [resolver]\nkind = \"qp\"\nmode = \"weighted\"\n\n\
         [[resolver.level]]\ntasks = [\"torque\", {{ objective = \"joint_centering\", gain = 2.0 }}]\n\n\
         [[obstacle]]\nname = \"wall\"\nbox = {{ center = [0, 0, 2], half_extents = [1, 1, 0.1] }}\n\n\
         [[obstacle]]\nname = \"ball\"\nsphere = {{ center = [2, 0, 0], radius = 0.2 }}\n\n\
         [clearance]\ninfluence = 0.2\nsafety = 0.05\n"
    );
    let p = parse(&src).unwrap();
    let r = p.resolver.expect("a [resolver] table");
    let qp = r.as_qp().expect("kind = \"qp\"");
    assert_eq!((qp.settings.mode, qp.levels.len()), (trident::resolve::qp::Mode::Weighted, 1));
    let names: Vec<&str> = p.world.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["link a", "wall", "ball"]);
    assert_eq!(p.world.bodies[0].joint, Some(JointId::new(0)));
    assert_eq!((p.world.settings.influence, p.world.settings.safety), (0.2, 0.05));
    // The bundled robot has a capsule on every link, three on the central
    // body that carries branches 2 and 3.
    let names: Vec<String> = parse(TRINAL16).unwrap().world.bodies.into_iter().map(|b| b.name).collect();
    assert_eq!(names.len(), 18);
    assert_eq!(names[5..8], ["link j5[0]", "link j5[1]", "link j5[2]"]);
}

#[test]
fn a_link_may_have_several_capsules_but_not_both_keys() {
    let two = "capsules = [\n  { a = [0, 0, 0], b = [1, 0, 0], radius = 0.05 },\n  { a = [1, 0, 0], b = [1, 1, 0], radius = 0.02 },\n]\n";
    let p = parse(&format!("{ONE_JOINT}{two}")).unwrap();
    let bodies: Vec<(&str, Option<usize>)> =
        p.world.bodies.iter().map(|b| (b.name.as_str(), b.joint.map(JointId::index))).collect();
    assert_eq!(bodies, [("link a[0]", Some(0)), ("link a[1]", Some(0))]);
    assert_eq!(
        p.world.bodies[1].shape,
        trident::geometry::Shape::Capsule {
            a: nalgebra::Vector3::new(1.0, 0.0, 0.0),
            b: nalgebra::Vector3::new(1.0, 1.0, 0.0),
            radius: 0.02
        }
    );
    let both = format!("{ONE_JOINT}capsule = {{ a = [0, 0, 0], b = [1, 0, 0], radius = 0.05 }}\n{two}");
    let at = key_line(&both, A, "capsules");
    assert_refused(&both, at, "robot.branch[0].joint[0].capsules", &["`capsule` or `capsules`, not both"]);
    let bad = format!("{ONE_JOINT}{}", two.replace("radius = 0.02", "radius = -0.02"));
    assert_refused(&bad, key_line(&bad, A, "capsules"), "robot.branch[0].joint[0].capsules[1]", &["radius ≥ 0"]);
}

#[test]
fn resolver_with_an_unknown_task_names_the_level_line() {
    let src = format!("{ONE_JOINT}\n[resolver]\nkind = \"qp\"\n\n[[resolver.level]]\ntasks = [\"torqe\"]\n");
    let line = line_of(&src, "tasks = [\"torqe\"]");
    assert_refused(&src, line, "resolver.level[0].tasks[0]", &["`torqe`", "neither a frame", "torque"]);
    let src = format!("{ONE_JOINT}\n[resolver]\nkind = \"qq\"\n");
    assert_refused(&src, line_of(&src, "kind = \"qq\""), "resolver.kind", &["qq"]);
}

#[test]
fn obstacles_need_exactly_one_valid_shape() {
    let both = format!("{ONE_JOINT}\n[[obstacle]]\nname = \"o\"\nsphere = {{ center = [0, 0, 0], radius = 1 }}\ncapsule = {{ a = [0, 0, 0], b = [1, 0, 0], radius = 1 }}\n");
    assert_refused(&both, line_of(&both, "[[obstacle]]"), "obstacle[0]", &["exactly one"]);
    let negative = format!("{ONE_JOINT}\n[[obstacle]]\nname = \"o\"\nsphere = {{ center = [0, 0, 0], radius = -1 }}\n");
    assert_refused(&negative, line_of(&negative, "sphere ="), "obstacle[0].sphere", &["radius"]);
    let tilted = format!("{ONE_JOINT}\n[[obstacle]]\nname = \"o\"\nbox = {{ center = [0, 0, 0], half_extents = [1, 1, 1], rotation = [[1, 0, 0], [0, 2, 0], [0, 0, 1]] }}\n");
    assert_refused(&tilted, line_of(&tilted, "box ="), "obstacle[0].box", &["orthonormal"]);
    // Every number of a shape must be finite.
    for (shape, field) in [
        ("sphere = { center = [nan, 0, 0], radius = 1 }", "sphere"),
        ("capsule = { a = [0, inf, 0], b = [1, 0, 0], radius = 1 }", "capsule"),
        ("capsule = { a = [0, 0, 0], b = [1, 0, -inf], radius = 1 }", "capsule"),
        ("box = { center = [0, 0, nan], half_extents = [1, 1, 1] }", "box"),
        ("box = { center = [0, 0, 0], half_extents = [1, inf, 1] }", "box"),
        ("box = { center = [0, 0, 0], half_extents = [1, 1, -1] }", "box"),
    ] {
        let src = format!("{ONE_JOINT}\n[[obstacle]]\nname = \"o\"\n{shape}\n");
        assert_refused(&src, line_of(&src, shape), &format!("obstacle[0].{field}"), &[]);
    }
    parse(&format!(
        "{ONE_JOINT}\n[[obstacle]]\nname = \"o\"\nbox = {{ center = [0, 0, 0], half_extents = [0, 0, 0] }}\n"
    ))
    .unwrap();
    // A capsule obstacle is placed as written.
    let capsule = format!(
        "{ONE_JOINT}\n[[obstacle]]\nname = \"bar\"\ncapsule = {{ a = [0, 0, 1], b = [1, 0, 1], radius = 0.1 }}\n"
    );
    let p = parse(&capsule).unwrap();
    let (a, b) = (nalgebra::Vector3::new(0.0, 0.0, 1.0), nalgebra::Vector3::new(1.0, 0.0, 1.0));
    assert_eq!(p.world.bodies.last().unwrap().shape, trident::geometry::Shape::Capsule { a, b, radius: 0.1 });
    let clearance = format!("{ONE_JOINT}\n[clearance]\ninfluence = 0.01\nsafety = 0.05\n");
    assert_refused(&clearance, line_of(&clearance, "[clearance]"), "clearance", &["safety < influence"]);
    // The bounds of each setting: safety may be 0, influence must exceed it, speed must be positive.
    let clearance = |keys: &str| format!("{ONE_JOINT}\n[clearance]\n{keys}\n");
    for keys in ["influence = 0.05\nsafety = 0.05", "speed = 0.0", "speed = -1.0", "safety = -1e-9", "speed = inf"] {
        let src = clearance(keys);
        assert_refused(&src, line_of(&src, "[clearance]"), "clearance", &["safety < influence and speed > 0"]);
    }
    let p = parse(&clearance("influence = 0.05\nsafety = 0.0\nspeed = 1e-300")).unwrap();
    assert_eq!((p.world.settings.influence, p.world.settings.safety, p.world.settings.speed), (0.05, 0.0, 1e-300));
}

#[test]
fn scenario_errors_name_the_frame_entry_and_field() {
    let scenario = |frame: &str, segment: &str| {
        format!(
            "{TRINAL16}\n[scenario]\ndt = 0.01\n\n[[scenario.frame]]\nframe = \"{frame}\"\nsegments = [{segment}]\n"
        )
    };
    let src = scenario("E9", "{ motion = \"hold\", duration = 1.0 }");
    assert_refused(&src, line_of(&src, "frame = \"E9\""), "scenario.frame[0].frame", &["`E9`", "E2, W3"]);
    let src = scenario("W2", "{ motion = \"hold\", duration = 1.0 }");
    assert_refused(&src, line_of(&src, "frame = \"W2\""), "scenario.frame[0].frame", &["start pose", "start.pose.W2"]);
    let src = scenario("E2", "{ motion = \"line\", duration = 1.0 }");
    assert_refused(&src, line_of(&src, "segments = ["), "scenario.frame[0].segments[0].by", &["needs `by`"]);
    // A key another motion takes is refused, not ignored.
    let arc = "{ motion = \"arc\", point = [0, 0, 0], axis = [0, 0, 1], angle = 1, by = [0, 0, 1], duration = 1.0 }";
    let src = scenario("E2", arc);
    let at = line_of(&src, "segments = [");
    assert_refused(
        &src,
        at,
        "scenario.frame[0].segments[0].by",
        &["motion `arc` does not take `by`", "point, axis, angle"],
    );
    let src = scenario("E2", "{ motion = \"hold\", duration = 1.0, distance = 0.1 }");
    assert_refused(&src, at, "scenario.frame[0].segments[0].distance", &["does not take `distance`", "no other key"]);
    let src = scenario("E2", "{ motion = \"arc\", point = [0, 0, 0], axis = [0, 0, 0], angle = 1, duration = 1.0 }");
    assert_refused(&src, line_of(&src, "segments = ["), "scenario.frame[0].segments[0].axis", &["non-zero"]);
    let src = format!("{TRINAL16}\n[scenario]\ndt = -0.01\n");
    assert_refused(&src, line_of(&src, "dt = -0.01"), "scenario.dt", &["positive"]);
    // A NaN or infinite value is blamed on its key, not on the duration.
    let src = scenario("E2", "{ motion = \"line\", by = [nan, 0, 0], duration = 1.0 }");
    assert_refused(&src, line_of(&src, "segments = ["), "scenario.frame[0].segments[0].by", &["finite", "NaN"]);
    let src = scenario("E2", "{ motion = \"arc\", point = [0, 0, 0], axis = [0, 0, 1], angle = inf, duration = 1.0 }");
    assert_refused(&src, line_of(&src, "segments = ["), "scenario.frame[0].segments[0].angle", &["finite", "inf"]);
}

#[test]
fn an_included_robot_carries_its_start_and_this_file_adds_to_it() {
    let dir = std::env::temp_dir().join(format!("trident-include-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("robot.toml"), TRINAL16).unwrap();
    let src =
        "include = \"robot.toml\"\n\n[[obstacle]]\nname = \"ball\"\nsphere = { center = [2, 0, 0], radius = 0.1 }\n";
    let p = parse_problem(src, &dir.join("problem.toml")).unwrap();
    assert_eq!(p.model.nq(), 16);
    assert_eq!(p.start.poses.len(), 2, "the included start poses");
    assert_eq!(p.world.bodies.len(), 19, "18 link capsules and the ball");
    // Errors inside the included file name that file; a missing one names the include line.
    std::fs::write(dir.join("bad.toml"), TRINAL16.replacen("velocity = 0.2", "velocity = -0.2", 1)).unwrap();
    let err = parse_problem("include = \"bad.toml\"\n", &dir.join("problem.toml")).unwrap_err().to_string();
    assert!(err.contains("bad.toml:") && err.contains("velocity"), "{err}");
    let err = parse_problem("\ninclude = \"nowhere.toml\"\n", &dir.join("problem.toml")).unwrap_err().to_string();
    assert!(err.contains("problem.toml:2:") && err.contains("cannot read"), "{err}");
    let both = format!("include = \"robot.toml\"\n{ONE_JOINT}");
    assert!(parse_problem(&both, &dir.join("p.toml")).unwrap_err().to_string().contains("not both"));
    std::fs::write(dir.join("loop.toml"), "include = \"loop.toml\"\n").unwrap();
    let err = parse_problem("include = \"loop.toml\"\n", &dir.join("p.toml")).unwrap_err().to_string();
    assert!(err.contains("nested includes"), "{err}");
    // A chain of eight includes is read through; a ninth is refused.
    let chain = |n: usize| {
        for k in 1..n {
            std::fs::write(dir.join(format!("chain{k}.toml")), format!("include = \"chain{}.toml\"\n", k + 1)).unwrap();
        }
        std::fs::write(dir.join(format!("chain{n}.toml")), TRINAL16).unwrap();
        parse_problem("include = \"chain1.toml\"\n", &dir.join("top.toml"))
    };
    assert_eq!(chain(8).unwrap().model.nq(), 16);
    let err = chain(9).unwrap_err().to_string();
    assert!(err.contains("chain8.toml:1:") && err.contains("more than 8 nested includes"), "{err}");
    // What an included URDF robot's import left out is said of the includer too.
    let shapes = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/urdf/shapes.urdf");
    std::fs::write(dir.join("urdf.toml"), format!("[robot]\nurdf = {shapes:?}\n")).unwrap();
    let base = load_problem(dir.join("urdf.toml")).unwrap();
    assert!(base.notes.iter().any(|n| n.contains("mesh")), "{:?}", base.notes);
    let p = parse_problem("include = \"urdf.toml\"\n", &dir.join("top.toml")).unwrap();
    assert_eq!(p.notes, base.notes);
}

#[test]
fn a_frame_tracked_after_a_switch_moves_along_segments_of_its_own() {
    let robot = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal15.toml");
    let walk =
        edit(include_str!("../problems/walk.toml"), "include = \"trinal15.toml\"", &format!("include = {robot:?}"));
    let after = "[[scenario.switch.frame]]\nframe = \"E1\"\n";
    assert!(parse(&walk).is_ok());
    // Errors in a switch's frames are placed at the switch.
    let switch = line_of(&walk, "[[scenario.switch]]");
    // A grasp is not re-made at a switch: `carried_by` there was ignored.
    let carried = edit_after(&walk, after, "segments = [", "carried_by = \"E3\"\nsegments = [");
    assert_refused(&carried, switch, "scenario.switch[0].frame[0].carried_by", &["`segments`, not `carried_by`"]);
    // Nor does a frame listed without segments hold still in silence.
    let bare = edit(&walk, after, &format!("[[scenario.switch.frame]]\nframe = \"E3\"\n\n{after}"));
    assert_refused(&bare, switch, "scenario.switch[0].frame[0].segments", &["give the frame's `segments`"]);
}

/// A `[resolver]` table read by serde alone (as a library user's own file
/// would be) becomes the chosen resolver's settings over its defaults, and
/// a key that resolver does not read is refused there too.
#[test]
fn a_resolver_table_deserializes_into_its_resolvers_own_settings() {
    use trident::problem::resolver::{QpSpec, ResolverKind, ResolverSpec};
    use trident::{NullSpace, PinvSettings, QpSettings, ResolvedRateSettings};
    let qp: ResolverSpec = toml::from_str("kind = \"qp\"\nwarm_start = false\ngain = 4.0\nlocked = [\"j1\"]").unwrap();
    let settings = QpSettings { warm_start: false, ..QpSettings::default() };
    assert_eq!(qp, ResolverSpec::Qp(QpSpec { settings, gain: 4.0, locked: vec!["j1".into()], levels: Vec::new() }));
    // Without `kind`, the paper's unified resolver.
    let unified: ResolverSpec =
        toml::from_str("damping = 0.1\nnull_space = { kind = \"manipulability\", gain = 0.5 }").unwrap();
    let expected = ResolvedRateSettings {
        pinv: PinvSettings { damping: 0.1, ..PinvSettings::default() },
        null_space: NullSpace::Manipulability { gain: 0.5 },
        ..ResolvedRateSettings::default()
    };
    assert_eq!(unified, ResolverSpec::Unified(expected));
    assert_eq!((qp.gain(), unified.gain()), (4.0, trident::resolve::DEFAULT_GAIN));
    let wrist = ResolverSpec::of_kind(ResolverKind::Wrist).with_gain(3.0);
    assert_eq!((wrist.gain(), wrist.kind()), (3.0, ResolverKind::Wrist));
    assert_eq!(unified.with_gain(2.5).gain(), 2.5);
    assert_eq!(qp.clone().with_gain(0.5).as_qp().map(|s| s.gain), Some(0.5));
    let e = toml::from_str::<ResolverSpec>("kind = \"qp\"\ndamping = 0.1").unwrap_err().to_string();
    assert!(e.contains("resolver.damping: is read only by the unified and wrist resolvers"), "{e}");
    let e = toml::from_str::<ResolverSpec>("kind = \"wrist\"\nlocked = [\"j1\"]").unwrap_err().to_string();
    assert!(e.contains("resolver.locked[0]: only the QP resolver"), "{e}");
}

/// In problem files the gradient objectives are directional unless
/// `form = "full"` (the levels below keep one row, or all of them), and
/// `form` is refused where it means nothing.
#[test]
fn problem_files_choose_the_form_of_a_gradient_objective() {
    let seed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    let rows = |objective: &str| {
        let text = format!(
            "{seed}\n[resolver]\nkind = \"qp\"\n[[resolver.level]]\ntasks = [\"E2\"]\n[[resolver.level]]\ntasks = [{objective}]\n"
        );
        let p = trident::parse_problem(&text, "form.toml".as_ref()).map_err(|e| e.to_string())?;
        let frames = [p.model.frame_id("E2").unwrap()];
        let qp =
            p.resolver.unwrap().as_qp().expect("a QP").build(&p.model, &frames, &p.world).map_err(|e| e.to_string())?;
        Ok::<_, String>(qp.problem().levels[1].kept.nrows())
    };
    assert_eq!(rows("\"manipulability\""), Ok(1));
    assert_eq!(rows("{ objective = \"joint_centering\", form = \"directional\" }"), Ok(1));
    assert_eq!(rows("{ objective = \"clearance\", form = \"full\" }"), Ok(16));
    let err = rows("{ objective = \"torque\", form = \"full\" }").unwrap_err();
    assert!(err.contains("`form` is for the gradient objectives"), "{err}");
}

/// `posture` in a problem file: towards `q`, or without `q` towards the
/// configuration of the first step. Alone at level 1, with every joint far
/// from its bounds, the step is θ̇ = K (q_ref − q).
#[test]
fn problem_files_give_a_posture_towards_q_or_towards_the_start() {
    let seed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    let (_, _, q0) = seed_robot_at_start();
    let build = |task: &str| {
        let text = format!("{seed}\n[resolver]\nkind = \"qp\"\n[[resolver.level]]\ntasks = [{task}]\n");
        let p = trident::parse_problem(&text, "posture.toml".as_ref()).map_err(|e| e.to_string())?;
        let qp =
            p.resolver.unwrap().as_qp().expect("a QP").build(&p.model, &[], &p.world).map_err(|e| e.to_string())?;
        Ok::<_, String>((p.model, qp))
    };
    let step = |model: &Model, qp: &mut QpResolver, q: &[f64]| {
        let r = qp.step(model, &State { q: q.to_vec(), qd: vec![0.0; q.len()] }, &[], 0.01);
        assert_eq!(r.status, Status::Solved);
        r.qd.clone()
    };
    // Small offsets, so that no velocity or acceleration bound binds.
    let offset: Vec<f64> = (0..q0.len()).map(|j| 1e-4 * (j as f64 - 7.5)).collect();
    let moved: Vec<f64> = q0.iter().zip(&offset).map(|(q, d)| q + d).collect();
    let list = |v: &[f64]| v.iter().map(|x| format!("{x:e}")).collect::<Vec<_>>().join(", ");

    let (model, mut qp) =
        build(&format!("{{ objective = \"posture\", gain = 2.0, form = \"full\", q = [{}] }}", list(&moved))).unwrap();
    let qd = step(&model, &mut qp, &q0);
    for j in 0..q0.len() {
        assert!((qd[j] - 2.0 * offset[j]).abs() < 1e-12, "joint {j}: {} for {}", qd[j], 2.0 * offset[j]);
    }

    let (model, mut qp) = build("{ objective = \"posture\", gain = 2.0, form = \"full\" }").unwrap();
    assert!(step(&model, &mut qp, &q0).iter().all(|v| v.abs() < 1e-12), "the first step holds its posture");
    let qd = step(&model, &mut qp, &moved);
    for j in 0..q0.len() {
        assert!((qd[j] + 2.0 * offset[j]).abs() < 1e-12, "joint {j}: {} for {}", qd[j], -2.0 * offset[j]);
    }

    let refused = |task: &str| build(task).err().expect("refused");
    let e = refused("{ objective = \"posture\", q = [0.0, 1.0] }");
    assert!(e.contains("resolver.level[0].tasks[0]") && e.contains("`q` has 2 values; the robot has 16 joints"), "{e}");
    let e = refused(&format!("{{ objective = \"joint_centering\", q = [{}] }}", list(&q0)));
    assert!(e.contains("`q` is for `posture`, not `joint_centering`"), "{e}");
    let e = refused(&format!("{{ objective = \"posture\", q = [nan, {}] }}", list(&q0[1..])));
    assert!(e.contains("`q` must be finite, got NaN"), "{e}");
}

/// Every QP setting can be set from a problem file, `rcond` and
/// `task_tolerance` too, and is checked where it is read.
#[test]
fn problem_files_set_the_qp_rank_cut_off_and_task_tolerance() {
    let seed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    let settings = |keys: &str| {
        let text = format!("{seed}\n[resolver]\nkind = \"qp\"\n{keys}\n");
        let p = trident::parse_problem(&text, "settings.toml".as_ref()).map_err(|e| e.to_string())?;
        let qp =
            p.resolver.unwrap().as_qp().expect("a QP").build(&p.model, &[p.model.frame_id("E2").unwrap()], &p.world);
        Ok::<_, String>(*qp.map_err(|e| e.to_string())?.settings())
    };
    let s = settings("rcond = 1e-6\ntask_tolerance = 2e-5").unwrap();
    assert_eq!((s.rcond, s.task_tolerance), (1e-6, 2e-5));
    let d = settings("").unwrap();
    assert_eq!((d.rcond, d.task_tolerance), (QpSettings::default().rcond, QpSettings::default().task_tolerance));
    for (key, value) in [("rcond", "0.0"), ("task_tolerance", "-1e-3")] {
        let e = settings(&format!("{key} = {value}")).unwrap_err();
        assert!(e.contains(&format!("resolver.{key}")) && e.contains("must be finite and positive"), "{e}");
    }
}

/// A `[resolver]` key that the chosen resolver would not read, or a NaN
/// where a number is read, is refused rather than ignored.
/// `key` under a QP `[resolver]` of the seed robot's file loads.
#[track_caller]
fn ok_qp(seed: &str, key: &str) {
    let text = format!("{seed}\n[resolver]\nkind = \"qp\"\n{key}\n");
    if let Err(e) = trident::parse_problem(&text, "ok.toml".as_ref()) {
        panic!("{key}: {e}");
    }
}

#[test]
fn problem_files_refuse_resolver_keys_that_would_be_ignored_or_are_not_numbers() {
    let seed = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/trinal16.toml")).unwrap();
    let refused = |keys: &str| {
        let text = format!("{seed}\n[resolver]\n{keys}\n");
        trident::parse_problem(&text, "keys.toml".as_ref()).map(|_| ()).unwrap_err().to_string()
    };
    let e = refused("kind = \"unified\"\ndamping = nan");
    assert!(e.contains("resolver.damping: must be finite and not negative, got NaN"), "{e}");
    let e = refused("kind = \"wrist\"\ndamping = -0.1");
    assert!(e.contains("resolver.damping: must be finite and not negative, got -0.1"), "{e}");
    let e = refused("kind = \"unified\"\nnull_space = { kind = \"joint_centering\", gain = inf }");
    assert!(e.contains("resolver.null_space.gain: must be finite and not negative, got inf"), "{e}");
    let e = refused("kind = \"qp\"\nnull_space = { kind = \"manipulability\", gain = 0.5 }");
    assert!(e.contains("resolver.null_space: is for the unified and wrist resolvers"), "{e}");
    let e = refused("kind = \"unified\"\n[[resolver.level]]\ntasks = [\"E2\"]");
    assert!(e.contains("resolver.level: only the QP resolver"), "{e}");
    // Every QP setting, given to a pseudo-inverse resolver; damping to the QP.
    for key in [
        "mode = \"weighted\"",
        "limit_zone = 0.1",
        "level_tolerance = 1e-6",
        "regularization = 1e-8",
        "max_iterations = 50",
        "tolerance = 1e-8",
        "iterative_refinement = false",
        "solver = \"clarabel\"",
        "warm_start = false",
    ] {
        let name = key.split(' ').next().unwrap();
        let e = refused(&format!("kind = \"wrist\"\n{key}"));
        let expected =
            format!("resolver.{name}: is read only by the QP resolver (kind = \"qp\"), not by kind = \"wrist\"");
        assert!(e.contains(&expected), "{e}");
        ok_qp(&seed, key);
    }
    let e = refused("kind = \"qp\"\ndamping = 0.01");
    assert!(
        e.contains("resolver.damping: is read only by the unified and wrist resolvers, not by kind = \"qp\""),
        "{e}"
    );
    // The same keys where they are read.
    let ok = |keys: &str| trident::parse_problem(&format!("{seed}\n[resolver]\n{keys}\n"), "ok.toml".as_ref());
    ok("kind = \"unified\"\ndamping = 0.01\nnull_space = { kind = \"joint_centering\", gain = 0.5 }").unwrap();
    ok("kind = \"qp\"\n[[resolver.level]]\ntasks = [\"E2\"]").unwrap();
    // Every kind reads task_tolerance: the paper's resolvers as their
    // residual's tolerance, the QP as its level 1's; the rest stay defaults.
    use trident::problem::resolver::ResolverSpec;
    use trident::ResolvedRateSettings;
    let unified = ok("kind = \"unified\"\ntask_tolerance = 1e-6").unwrap().resolver.unwrap();
    assert_eq!(
        unified,
        ResolverSpec::Unified(ResolvedRateSettings { tolerance: 1e-6, ..ResolvedRateSettings::default() })
    );
    let wrist = ok("kind = \"wrist\"\ntask_tolerance = 1e-5\nrcond = 1e-7").unwrap().resolver.unwrap();
    let mut expected = ResolvedRateSettings { tolerance: 1e-5, ..ResolvedRateSettings::default() };
    expected.pinv.rcond = 1e-7;
    assert_eq!(wrist, ResolverSpec::Wrist(expected));
    let qp = ok("kind = \"qp\"\ntask_tolerance = 1e-6").unwrap().resolver.unwrap();
    assert_eq!(qp.as_qp().unwrap().settings, QpSettings { task_tolerance: 1e-6, ..QpSettings::default() });
}

/// A level's weight and a task's gain must be finite and positive; the
/// error names the field and the level's line.
#[test]
fn resolver_levels_refuse_weights_and_gains_that_are_not_positive() {
    let level = |body: &str| {
        format!("{ONE_JOINT}\n[resolver]\nkind = \"qp\"\n\n[[resolver.level]]\ntasks = [\"torque\"]\n\n[[resolver.level]]\n{body}\n")
    };
    let src = level("weight = 0.0\ntasks = [\"min_velocity\"]");
    assert_refused(&src, line_of(&src, "weight = 0.0"), "resolver.level[1].weight", &["finite and positive, got 0"]);
    for gain in ["0.0", "-1.0", "inf", "nan"] {
        let src = level(&format!("tasks = [\"min_velocity\", {{ objective = \"joint_centering\", gain = {gain} }}]"));
        let e =
            assert_refused(&src, line_of(&src, "tasks = [\"min_velocity\""), "resolver.level[1].tasks[1].gain", &[]);
        assert!(e.message.starts_with("must be finite and positive, got "), "{e:?}");
    }
    parse(&level("weight = 1e-300\ntasks = [{ objective = \"joint_centering\", gain = 1e-300 }]")).unwrap();
}

/// `required` marks a level below the first that a step must meet; level
/// 1 always must, so `required = false` there is refused at its line.
#[test]
fn a_level_below_the_first_may_be_required_and_level_1_always_is() {
    let levels = |first: &str, second: &str| {
        format!(
            "{ONE_JOINT}\n[resolver]\nkind = \"qp\"\n\n[[resolver.level]]\ntasks = [\"torque\"]\n{first}\n\n\
             [[resolver.level]]\ntasks = [\"min_velocity\"]\n{second}\n"
        )
    };
    let spec = parse(&levels("required = true", "required = true")).unwrap().resolver.unwrap();
    let required: Vec<Option<bool>> = spec.as_qp().unwrap().levels.iter().map(|l| l.get_ref().required).collect();
    assert_eq!(required, [Some(true), Some(true)]);
    let spec = parse(&levels("", "")).unwrap().resolver.unwrap();
    assert!(spec.as_qp().unwrap().levels.iter().all(|l| l.get_ref().required.is_none()));
    let src = levels("required = false", "");
    assert_refused(
        &src,
        line_of(&src, "required = false"),
        "resolver.level[0].required",
        &["level 1 is always required"],
    );
}

/// `com` on a robot whose links are all massless (ONE_JOINT gives no
/// mass) has no centre of mass to hold: refused at the task, not a panic.
#[test]
fn the_centre_of_mass_of_a_massless_robot_is_refused_at_its_task() {
    let src =
        format!("{ONE_JOINT}\n[resolver]\nkind = \"qp\"\n\n[[resolver.level]]\ntasks = [\"min_velocity\", \"com\"]\n");
    assert_refused(
        &src,
        line_of(&src, "tasks = [\"min"),
        "resolver.level[0].tasks[1]",
        &["massless", "no centre of mass"],
    );
    let src = src.replace("\"com\"", "{ objective = \"com\", gain = 2.0 }");
    assert_refused(&src, line_of(&src, "tasks = [\"min"), "resolver.level[0].tasks[1]", &["massless"]);
}

/// A table that gives only its kind is that resolver with every default.
#[test]
fn a_resolver_table_of_a_kind_alone_is_that_resolver_with_its_defaults() {
    use trident::problem::resolver::{ResolverKind, ResolverSpec, ResolverTable};
    for kind in [ResolverKind::Unified, ResolverKind::Wrist, ResolverKind::Qp] {
        let spec = ResolverSpec::try_from(ResolverTable::of_kind(kind)).unwrap();
        assert_eq!((spec.kind(), &spec), (kind, &ResolverSpec::of_kind(kind)));
    }
}

/// Every objective the `[resolver]` table documents is known by its name.
#[test]
fn every_objective_is_known_by_its_name() {
    let objectives = [
        "torque",
        "kinetic_energy",
        "manipulability",
        "clearance",
        "joint_centering",
        "posture",
        "min_velocity",
        "min_acceleration",
    ];
    for name in objectives {
        let src = format!("{ONE_JOINT}\n[resolver]\nkind = \"qp\"\n\n[[resolver.level]]\ntasks = [\"{name}\"]\n");
        parse(&src).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    // The momentum and the centre of mass need links with mass, which
    // ONE_JOINT's have not; TRINAL16's have.
    for name in ["momentum", "com"] {
        let src = format!("{TRINAL16}\n[resolver]\nkind = \"qp\"\n\n[[resolver.level]]\ntasks = [\"{name}\"]\n");
        parse(&src).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

/// A relative task needs two frames: one relative to itself is refused.
#[test]
fn a_relative_task_needs_two_frames() {
    let task = |task: &str| format!("{TRINAL16}\n[resolver]\nkind = \"qp\"\n\n[[resolver.level]]\ntasks = [{task}]\n");
    parse(&task("{ relative = \"E3\", to = \"E2\" }")).unwrap();
    let src = task("{ relative = \"E3\", to = \"E3\" }");
    assert_refused(
        &src,
        line_of(&src, "tasks = [{ relative"),
        "resolver.level[0].tasks[0]",
        &["`E3` relative to itself"],
    );
}

/// A scenario may record up to the limit's joint-steps, and not one more.
#[test]
fn a_scenario_may_record_exactly_the_limits_joint_steps() {
    use trident::problem::{parse_problem_with, InputLimits};
    // 1 s at 10 ms: 101 steps of 16 joints.
    let src = format!(
        "{TRINAL16}\n[scenario]\ndt = 0.01\n\n[[scenario.frame]]\nframe = \"E2\"\nsegments = [{{ motion = \"hold\", duration = 1.0 }}]\n"
    );
    let at = |joint_steps| {
        parse_problem_with(&src, Path::new("x.toml"), &InputLimits { joint_steps, ..InputLimits::default() })
    };
    assert!(at(1616).is_ok());
    let e = at(1615).unwrap_err().to_string();
    assert!(e.contains("scenario.dt: 101 steps of 16 joints make 1.616e3 joint-steps"), "{e}");
}

/// The start poses as IK targets: each frame with its pose, in the file's order.
#[test]
fn the_start_poses_are_the_ik_targets() {
    let p = parse(TRINAL16).unwrap();
    let targets: Vec<_> = p.start.pose_targets().into_iter().map(|t| (t.frame, t.pose)).collect();
    assert_eq!(targets.len(), 2);
    assert_eq!(targets, p.start.poses);
    assert_eq!(targets[0].0, p.model.frame_id("E2").unwrap());
}
