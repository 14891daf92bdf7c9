//! Joint limits as one box on θ̇ per step: velocity bounds, position limits
//! after integration (θ + θ̇·dt stays in [lo, hi]) with a damping zone,
//! acceleration bounds, and locked joints.

use super::report::Conflicts;
use crate::model::{JointId, Model};

/// Writes lower[j] ≤ θ̇_j ≤ upper[j]; without `accelerate`, the
/// acceleration bounds are left out (the braking toward a limit stays).
///
/// Where a joint's acceleration bound cannot be met together with its
/// position and velocity limits, `conflicts` learns which joint: inside its
/// limits (`braking`: approaching one faster than it can brake) position and
/// velocity win, and of what they allow the speed nearest the acceleration
/// bound is kept; outside them (`outside`: a robot switched on past a limit)
/// the acceleration bound wins, and the joint heads back as fast as it
/// allows.
///
/// Toward a limit at distance d the speed is at most min(v_max, d/dt, the
/// braking speed √(2 a d)) for a joint with an acceleration bound a, and
/// min(v_max, d/dt, v_max·d/zone) for one without, so joints reach the limit
/// at zero speed, never pass it after integration, and brake no harder than
/// they may. A joint already past a limit is driven back at up to
/// v_max.
#[allow(clippy::too_many_arguments)]
pub(crate) fn joint_box(
    model: &Model,
    q: &[f64],
    qd_prev: &[f64],
    dt: f64,
    locked: &[bool],
    zone: f64,
    accelerate: bool,
    lower: &mut [f64],
    upper: &mut [f64],
    mut conflicts: Option<&mut Conflicts>,
) {
    for (j, joint) in model.joints().iter().enumerate() {
        if locked[j] {
            lower[j] = 0.0;
            upper[j] = 0.0;
            continue;
        }
        let l = &joint.limits;
        let toward = |d: f64, accel: Option<f64>| -> f64 {
            if d < 0.0 {
                return (d / dt).max(-l.velocity); // negative: must move away
            }
            let mut s = l.velocity.min(d / dt);
            match accel {
                // Braking at a, in whole steps: the joint reaches the limit at
                // rest. The zone's linear slow-down would brake harder than a.
                Some(a) => {
                    let half = 0.5 * a * dt;
                    s = s.min((2.0 * a * d + half * half).sqrt() - half);
                }
                None if zone > 0.0 => s = s.min(l.velocity * d / zone),
                None => {}
            }
            s
        };
        let (d_lo, d_hi) = (q[j] - l.lower, l.upper - q[j]);
        let (lo, hi) = (-toward(d_lo, l.acceleration), toward(d_hi, l.acceleration));
        match l.acceleration.filter(|_| accelerate) {
            Some(a) => {
                let (alo, ahi) = (qd_prev[j] - a * dt, qd_prev[j] + a * dt);
                if alo.max(lo) <= ahi.min(hi) {
                    lower[j] = alo.max(lo);
                    upper[j] = ahi.min(hi);
                } else if d_lo < 0.0 || d_hi < 0.0 {
                    // Outside: of the window the acceleration bound allows,
                    // the speed nearest the way back, [lo, hi]. The window
                    // misses it, so its point nearest lo is nearest hi too.
                    if let Some(c) = conflicts.as_deref_mut() {
                        c.outside.push(JointId::new(j));
                    }
                    let back = lo.clamp(alo, ahi).clamp(-l.velocity, l.velocity);
                    lower[j] = back;
                    upper[j] = back;
                } else {
                    // Position and velocity win; of what they allow, take the
                    // speed nearest the acceleration bound.
                    if let Some(c) = conflicts.as_deref_mut() {
                        c.braking.push(JointId::new(j));
                    }
                    lower[j] = alo.clamp(lo, hi);
                    upper[j] = ahi.clamp(lo, hi);
                }
            }
            None => {
                lower[j] = lo;
                upper[j] = hi;
            }
        }
        if lower[j] > upper[j] {
            // Past both limits at once is impossible; past one, move back.
            let mid = 0.5 * (lower[j] + upper[j]);
            lower[j] = mid;
            upper[j] = mid;
        }
    }
}
