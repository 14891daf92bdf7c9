//! An MJCF `<geom>`: its shape and place in its body, the mass and inertia
//! MuJoCo gives it (`inertiafromgeom`), and the collision shape trident
//! watches it as.
//!
//! - **Placed** by `pos` and an orientation, or by `fromto` (capsule,
//!   cylinder, box, ellipsoid: the centre between the two points, z from
//!   the second to the first, as MuJoCo has it, half their distance the
//!   half-length; a box's or ellipsoid's other two half-sizes both
//!   `size[0]`).
//! - **Mass**: `mass`, else `density` (default 1000 kg/m³) times the volume;
//!   the inertia of a solid sphere, capsule (a cylinder and two
//!   hemispheres), cylinder, box or ellipsoid of that mass. Meshes, planes
//!   and height fields have none here: a body whose inertia would need one
//!   is refused (give it an `<inertial>`).
//! - **Collision**: spheres and boxes as they are, capsules as capsules, a
//!   cylinder as the capsule of the same axis segment and radius (it
//!   contains the cylinder), as the URDF import does. Ellipsoids, meshes,
//!   planes and height fields are skipped with a note. A geom with `contype`
//!   and `conaffinity` both 0 (visual only) is no collision body.

use std::f64::consts::PI;

use nalgebra::{Matrix3, Vector3};

use super::document::{Document, Node};
use super::frame::{fromto, local_pose, number, numbers};
use super::MjcfError;
use crate::geometry::Shape;
use crate::math::Se3;
use crate::model::Inertia;

/// The geom types trident reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Kind {
    Sphere,
    Capsule,
    Cylinder,
    Box,
    Ellipsoid,
    /// A mesh, plane, height field or SDF: no volume computed here, no collision shape.
    Other,
}

/// One geom, read.
#[derive(Clone, Debug)]
pub(super) struct Geom {
    pub kind: Kind,
    /// Its `type` as written (`mesh`, `plane`, ...), for notes.
    pub type_name: String,
    /// Its `mesh`, if it names one.
    pub mesh: Option<String>,
    /// Its pose in its body's frame.
    pub local: Se3,
    /// The size as MuJoCo keeps it (unused values 0): radius, half-length, half-sizes.
    pub size: [f64; 3],
    /// The `mass` given, if any.
    pub mass: Option<f64>,
    pub density: f64,
    pub group: i64,
    pub contype: i64,
    pub conaffinity: i64,
}

impl Geom {
    /// Reads `node`, of class `class`.
    pub fn read(doc: &Document, node: &Node, class: &str) -> Result<Geom, MjcfError> {
        let type_value = doc.value(node, class, "type");
        let type_name = type_value.as_ref().map_or("sphere", |v| v.text).to_string();
        let kind = match type_name.as_str() {
            "sphere" => Kind::Sphere,
            "capsule" => Kind::Capsule,
            "cylinder" => Kind::Cylinder,
            "box" => Kind::Box,
            "ellipsoid" => Kind::Ellipsoid,
            "mesh" | "plane" | "hfield" | "sdf" => Kind::Other,
            other => {
                let v = type_value.expect("a type other than the default is written");
                let message = format!(
                    "{} type=\"{other}\": unknown geom type; MuJoCo's are sphere, capsule, ellipsoid, cylinder, box, mesh, plane, hfield, sdf",
                    node.label()
                );
                return Err(doc.error_at(v.file, v.line, message));
            }
        };
        let size_value = doc.value(node, class, "size");
        let mut size = [0.0; 3];
        if let Some(v) = &size_value {
            let parsed: Result<Vec<f64>, _> = v.text.split_whitespace().map(str::parse::<f64>).collect();
            let fail = |why: &str| doc.error_at(v.file, v.line, format!("{} size=\"{}\": {why}", node.label(), v.text));
            let values = parsed.map_err(|_| fail("expected one to three numbers"))?;
            if values.is_empty() || values.len() > 3 {
                return Err(fail("expected one to three numbers"));
            }
            if !values.iter().all(|x| x.is_finite() && *x >= 0.0) {
                return Err(fail("sizes must be finite and ≥ 0"));
            }
            size[..values.len()].copy_from_slice(&values);
        }
        let local = match (fromto(doc, node, class)?, kind) {
            (Some((pose, half)), Kind::Capsule | Kind::Cylinder | Kind::Box | Kind::Ellipsoid) => {
                // A box or ellipsoid along `fromto` is as wide as it is deep: size[0].
                if matches!(kind, Kind::Capsule | Kind::Cylinder) {
                    size[1] = half;
                } else {
                    size = [size[0], size[0], half];
                }
                pose
            }
            (Some(_), _) => {
                let message =
                    format!("{} fromto: only a capsule, cylinder, box or ellipsoid takes `fromto`", node.label());
                return Err(doc.error(node, message));
            }
            (None, _) => local_pose(doc, node, class)?,
        };
        let needed = match kind {
            Kind::Sphere => 1,
            Kind::Capsule | Kind::Cylinder => 2,
            Kind::Box | Kind::Ellipsoid => 3,
            Kind::Other => 0,
        };
        if let Some(k) = size[..needed].iter().position(|s| *s <= 0.0) {
            let message = format!("{}: a {type_name} needs size[{k}] > 0 (size or fromto)", node.label());
            let (file, line) = size_value.map_or((node.file, node.line), |v| (v.file, v.line));
            return Err(doc.error_at(file, line, message));
        }
        let mass = numbers(doc, node, class, "mass", 1)?.map(|v| v[0]);
        let density = number(doc, node, class, "density", 1000.0)?;
        if mass.is_some_and(|m| m < 0.0) || density < 0.0 {
            return Err(doc.error(node, format!("{}: mass and density must be ≥ 0", node.label())));
        }
        if doc.value(node, class, "shellinertia").is_some_and(|v| v.text == "true") {
            let message = format!("{} shellinertia=\"true\": shell inertias are not supported", node.label());
            return Err(doc.error(node, message));
        }
        let integer = |key: &str, default: i64| -> Result<i64, MjcfError> {
            match doc.value(node, class, key) {
                None => Ok(default),
                Some(v) => v.text.trim().parse().map_err(|_| {
                    doc.error_at(v.file, v.line, format!("{} {key}=\"{}\": expected an integer", node.label(), v.text))
                }),
            }
        };
        Ok(Geom {
            kind,
            type_name,
            mesh: doc.value(node, class, "mesh").map(|v| v.text.to_string()),
            local,
            size,
            mass,
            density,
            group: integer("group", 0)?,
            contype: integer("contype", 1)?,
            conaffinity: integer("conaffinity", 1)?,
        })
    }

    /// The volume of a sphere, capsule, cylinder, box or ellipsoid.
    fn volume(&self) -> Option<f64> {
        let [a, b, c] = self.size;
        Some(match self.kind {
            Kind::Sphere => 4.0 / 3.0 * PI * a.powi(3),
            Kind::Capsule => PI * a * a * 2.0 * b + 4.0 / 3.0 * PI * a.powi(3),
            Kind::Cylinder => PI * a * a * 2.0 * b,
            Kind::Box => 8.0 * a * b * c,
            Kind::Ellipsoid => 4.0 / 3.0 * PI * a * b * c,
            Kind::Other => return None,
        })
    }

    /// Mass and inertia in the frame `body` places the geom's body in, as
    /// MuJoCo computes them; `None` for a shape without a volume here.
    pub fn inertia(&self, body: &Se3) -> Option<Inertia> {
        let volume = self.volume()?;
        let m = self.mass.unwrap_or(self.density * volume);
        let [a, b, c] = self.size;
        let principal = match self.kind {
            Kind::Sphere => Vector3::repeat(0.4 * m * a * a),
            Kind::Capsule => {
                // A cylinder of height h and two hemispheres, by volume.
                let h = 2.0 * b;
                let (cylinder, spheres) = (PI * a * a * h, 4.0 / 3.0 * PI * a.powi(3));
                let (mc, ms) = (m * cylinder / (cylinder + spheres), m * spheres / (cylinder + spheres));
                let across = mc * (3.0 * a * a + h * h) / 12.0 + ms * (0.4 * a * a + h * h / 4.0 + 3.0 * h * a / 8.0);
                Vector3::new(across, across, mc * a * a / 2.0 + ms * 0.4 * a * a)
            }
            Kind::Cylinder => {
                let across = m * (3.0 * a * a + 4.0 * b * b) / 12.0;
                Vector3::new(across, across, m * a * a / 2.0)
            }
            Kind::Box => Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b) * (m / 3.0),
            Kind::Ellipsoid => Vector3::new(b * b + c * c, a * a + c * c, a * a + b * b) * (m / 5.0),
            Kind::Other => return None,
        };
        let frame = *body * self.local;
        let r = frame.rotation;
        let rotational = r * Matrix3::from_diagonal(&principal) * r.transpose();
        Some(Inertia { mass: m, com: frame.translation, rotational: (rotational + rotational.transpose()) * 0.5 })
    }

    /// Whether MuJoCo would collide it with anything.
    pub fn collides(&self) -> bool {
        self.contype != 0 || self.conaffinity != 0
    }

    /// The collision shape in the space frame, the geom's body at `body`;
    /// `None` for the shapes trident has no primitive for.
    pub fn shape(&self, body: &Se3) -> Option<Shape> {
        let frame = *body * self.local;
        let [a, b, c] = self.size;
        let axis = || Shape::Capsule {
            a: frame.transform_point(&Vector3::new(0.0, 0.0, -b)),
            b: frame.transform_point(&Vector3::new(0.0, 0.0, b)),
            radius: a,
        };
        match self.kind {
            Kind::Sphere => Some(Shape::Sphere { center: frame.translation, radius: a }),
            Kind::Capsule | Kind::Cylinder => Some(axis()),
            Kind::Box => Some(Shape::Box { pose: frame, half_extents: Vector3::new(a, b, c) }),
            Kind::Ellipsoid | Kind::Other => None,
        }
    }
}
