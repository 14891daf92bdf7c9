//! Where an MJCF element sits in its body: `pos` and one of MuJoCo's five
//! ways to write an orientation (`quat`, `axisangle`, `euler`, `xyaxes`,
//! `zaxis`), read as MuJoCo's compiler reads them, and the numbers they are
//! written in.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use super::document::{Document, Node};
use super::MjcfError;
use crate::math::Se3;

/// The orientation attributes, one of which an element may give.
const ORIENTATIONS: [&str; 5] = ["quat", "axisangle", "euler", "xyaxes", "zaxis"];

/// `n` finite numbers from `key` of `node` (or its class), or `None` when neither gives it.
pub(super) fn numbers(
    doc: &Document,
    node: &Node,
    class: &str,
    key: &str,
    n: usize,
) -> Result<Option<Vec<f64>>, MjcfError> {
    let Some(v) = doc.value(node, class, key) else { return Ok(None) };
    let parsed: Result<Vec<f64>, _> = v.text.split_whitespace().map(str::parse::<f64>).collect();
    let fail = |why: &str| doc.error_at(v.file, v.line, format!("{} {key}=\"{}\": {why}", node.label(), v.text));
    let values = parsed.map_err(|_| fail(&format!("expected {n} number{}", if n == 1 { "" } else { "s" })))?;
    if values.len() != n {
        return Err(fail(&format!("expected {n} number{}, got {}", if n == 1 { "" } else { "s" }, values.len())));
    }
    if !values.iter().all(|x| x.is_finite()) {
        return Err(fail("has a non-finite value"));
    }
    Ok(Some(values))
}

/// One number, or `default`.
pub(super) fn number(doc: &Document, node: &Node, class: &str, key: &str, default: f64) -> Result<f64, MjcfError> {
    Ok(numbers(doc, node, class, key, 1)?.map_or(default, |v| v[0]))
}

/// Three numbers as a vector, or `default`.
pub(super) fn vector(
    doc: &Document,
    node: &Node,
    class: &str,
    key: &str,
    default: Vector3<f64>,
) -> Result<Vector3<f64>, MjcfError> {
    Ok(numbers(doc, node, class, key, 3)?.map_or(default, |v| Vector3::new(v[0], v[1], v[2])))
}

/// The element's pose in its parent's frame: `pos` (default 0) and its orientation (default none).
pub(super) fn local_pose(doc: &Document, node: &Node, class: &str) -> Result<Se3, MjcfError> {
    let pos = vector(doc, node, class, "pos", Vector3::zeros())?;
    Ok(Se3::new(rotation(doc, node, class)?, pos))
}

/// The pose a `fromto` gives a geom or site, and half the distance between
/// its two points; `None` without one. MuJoCo's z points from the second
/// point back to the first.
pub(super) fn fromto(doc: &Document, node: &Node, class: &str) -> Result<Option<(Se3, f64)>, MjcfError> {
    let Some(f) = numbers(doc, node, class, "fromto", 6)? else { return Ok(None) };
    let (a, b) = (Vector3::new(f[0], f[1], f[2]), Vector3::new(f[3], f[4], f[5]));
    let d = b - a;
    if d.norm() < 1e-12 {
        return Err(doc.error(node, format!("{} fromto: the two points coincide", node.label())));
    }
    Ok(Some((Se3::new(z_to(&-d.normalize()), (a + b) / 2.0), d.norm() / 2.0)))
}

/// The element's orientation: the one attribute of [`ORIENTATIONS`] it gives (its own, else its class's).
pub(super) fn rotation(doc: &Document, node: &Node, class: &str) -> Result<Matrix3<f64>, MjcfError> {
    let own: Vec<&str> = ORIENTATIONS.iter().copied().filter(|k| node.attribute(k).is_some()).collect();
    if own.len() > 1 {
        let message = format!("{}: give one orientation, not {}", node.label(), own.join(" and "));
        return Err(doc.error(node, message));
    }
    let key = match own.first() {
        Some(&k) => k,
        None => match ORIENTATIONS.iter().find(|k| doc.value(node, class, k).is_some()) {
            Some(&k) => k,
            None => return Ok(Matrix3::identity()),
        },
    };
    let v = doc.value(node, class, key).expect("found above");
    let fail = |why: &str| doc.error_at(v.file, v.line, format!("{} {key}=\"{}\": {why}", node.label(), v.text));
    let c = &doc.compiler;
    match key {
        "quat" => {
            let q = numbers(doc, node, class, key, 4)?.expect("given");
            let q = Quaternion::new(q[0], q[1], q[2], q[3]);
            if q.norm() < 1e-12 {
                return Err(fail("a zero quaternion"));
            }
            Ok(UnitQuaternion::from_quaternion(q).to_rotation_matrix().into_inner())
        }
        "axisangle" => {
            let a = numbers(doc, node, class, key, 4)?.expect("given");
            let axis = Vector3::new(a[0], a[1], a[2]);
            if axis.norm() < 1e-12 {
                return Err(fail("a zero axis"));
            }
            Ok(axis_angle(&axis.normalize(), c.radians(a[3])))
        }
        "euler" => {
            let a = numbers(doc, node, class, key, 3)?.expect("given");
            // MuJoCo: lowercase turns about the axes as already turned
            // (post-multiplied), uppercase about the parent's (pre-multiplied).
            let mut r = Matrix3::identity();
            for (axis, angle) in c.eulerseq.iter().zip(&a) {
                let unit = match axis.to_ascii_lowercase() {
                    b'x' => Vector3::x(),
                    b'y' => Vector3::y(),
                    _ => Vector3::z(),
                };
                let turn = axis_angle(&unit, c.radians(*angle));
                r = if axis.is_ascii_lowercase() { r * turn } else { turn * r };
            }
            Ok(r)
        }
        "xyaxes" => {
            let a = numbers(doc, node, class, key, 6)?.expect("given");
            let x = Vector3::new(a[0], a[1], a[2]);
            let y = Vector3::new(a[3], a[4], a[5]);
            if x.norm() < 1e-12 {
                return Err(fail("a zero x axis"));
            }
            let x = x.normalize();
            // y made orthogonal to x, as MuJoCo does.
            let y = y - x * x.dot(&y);
            if y.norm() < 1e-12 {
                return Err(fail("the y axis is zero or parallel to x"));
            }
            let y = y.normalize();
            Ok(Matrix3::from_columns(&[x, y, x.cross(&y)]))
        }
        _ => {
            let a = numbers(doc, node, class, key, 3)?.expect("given");
            let z = Vector3::new(a[0], a[1], a[2]);
            if z.norm() < 1e-12 {
                return Err(fail("a zero axis"));
            }
            Ok(z_to(&z.normalize()))
        }
    }
}

/// The rotation by `angle` about the unit `axis`.
pub(super) fn axis_angle(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_unchecked(*axis), angle).to_rotation_matrix().into_inner()
}

/// The smallest rotation taking z to the unit vector `z` (MuJoCo's: half a
/// turn about x when `z` is −z).
pub(super) fn z_to(z: &Vector3<f64>) -> Matrix3<f64> {
    let cross = Vector3::z().cross(z);
    let s = cross.norm();
    let axis = if s < 1e-10 { Vector3::x() } else { cross / s };
    axis_angle(&axis, s.atan2(z.z))
}
