//! Collision geometry: spheres, capsules and oriented boxes, and the signed
//! distance, witness points and normal between any two of them.
//!
//! Velocity dampers keep a link away from an obstacle by bounding
//! d/dt distance = normal · (ṗ_b − ṗ_a), so every pair returns a
//! [`Proximity`] whose normal is the gradient of the distance with respect to
//! a translation of shape b. Each shape is a core (a point, a segment or a box)
//! grown by a radius; the pairs reduce to exact core–core problems:
//!
//! - sphere and capsule pairs: exact segment–segment closest points;
//! - a sphere or capsule against a box: exact minimisation of the convex,
//!   piecewise quadratic squared distance along the segment;
//! - box–box: the closest of the 24 edge–box distances, exact when separated,
//!   and the separating-axis depth when they overlap.
//!
//! Nothing here allocates, and finite input never panics.
//!
//! # Example
//!
//! ```
//! use nalgebra::Vector3;
//! use trident::geometry::{proximity, Shape};
//!
//! let link = Shape::Capsule { a: Vector3::new(-1.0, 0.0, 0.0), b: Vector3::new(1.0, 0.0, 0.0), radius: 0.1 };
//! let ball = Shape::Sphere { center: Vector3::new(0.3, 0.0, 2.0), radius: 0.5 };
//! let p = proximity(&link, &ball);
//! assert!((p.distance - 1.4).abs() < 1e-12);
//! assert!((p.normal - Vector3::z()).norm() < 1e-12);
//! assert!((p.point_a - Vector3::new(0.3, 0.0, 0.1)).norm() < 1e-12);
//! ```

mod box_box;
mod bvh;
mod clearance;
mod direction;
mod oriented_box;
mod proximity;
mod segment;
mod shape;

pub use bvh::{Aabb, Bvh};
pub use clearance::{Body, Clearance, ClearanceSettings, LinkPairs, Near, World};
pub use proximity::{proximity, Proximity};
pub use shape::Shape;
