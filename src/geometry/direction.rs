//! Unit vectors that stay finite: a normal must never be NaN.

use nalgebra::Vector3;

/// v / |v|, or `None` for the zero (or non-finite) vector. Dividing by the
/// largest component first keeps tiny and huge vectors from under- or
/// overflowing in the norm.
pub(crate) fn unit(v: &Vector3<f64>) -> Option<Vector3<f64>> {
    let largest = v.amax();
    if !(largest > 0.0 && largest.is_finite()) {
        return None;
    }
    let scaled = v / largest;
    Some(scaled / scaled.norm())
}

/// A unit vector perpendicular to v, the same one every time; x when v = 0.
pub(crate) fn perpendicular(v: &Vector3<f64>) -> Vector3<f64> {
    // Crossing with the axis least aligned with v keeps the product well conditioned.
    let (x, y, z) = (v.x.abs(), v.y.abs(), v.z.abs());
    let axis = if x <= y && x <= z {
        Vector3::x()
    } else if y <= z {
        Vector3::y()
    } else {
        Vector3::z()
    };
    unit(&v.cross(&axis)).unwrap_or_else(Vector3::x)
}
