//! The QP's tolerances, named once. Each is relative to the size of what it
//! compares where that has a size: `FEASIBLE · (1 + |bound|)`.

/// How far a bound or damper may be crossed by rounding and still hold.
pub(crate) const FEASIBLE: f64 = 1e-10;

/// A bound or damper within this (relative) of the answer counts as active
/// in the report and in the face carried to the next step.
pub(crate) const ACTIVE: f64 = 1e-9;

/// A hard constraint that still needs a slack beyond this (m/s for a
/// damper, relative for a free joint's row) after the feasibility phase
/// is in true conflict with the rest.
pub(crate) const CONFLICT: f64 = 1e-9;

/// clarabel keeps dampers this far (m/s) inside their bound, so that its
/// tolerance cannot cross them.
pub(crate) const CLARABEL_MARGIN: f64 = 1e-9;

/// Active-set iterations allowed per level: a multiple of the constraints
/// that could enter the working set, and a few more.
pub(crate) fn active_set_budget(variables: usize, rows: usize) -> usize {
    3 * (variables + rows) + 10
}
