//! Time scalings s(τ) from 0 to 1 over a duration T.

/// How a segment's progress s runs from 0 to 1 over its duration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum TimeScaling {
    /// s = 10u³ − 15u⁴ + 6u⁵ (u = τ/T): zero velocity and acceleration at
    /// both ends, so twists and their rates are continuous across segments.
    #[default]
    Quintic,
    /// Constant acceleration for the first and last quarter of T, constant
    /// speed between: zero velocity at both ends, acceleration steps.
    Trapezoidal,
}

impl TimeScaling {
    /// (s, ds/dτ, d²s/dτ²) at time τ of a segment of duration `t` (> 0); τ is
    /// clamped to [0, t].
    pub fn at(self, tau: f64, t: f64) -> (f64, f64, f64) {
        let u = (tau / t).clamp(0.0, 1.0);
        match self {
            TimeScaling::Quintic => {
                let (u2, u3) = (u * u, u * u * u);
                let s = u3 * (10.0 - 15.0 * u + 6.0 * u2);
                let ds = 30.0 * u2 * (1.0 - u) * (1.0 - u) / t;
                let dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (t * t);
                (s, ds, dds)
            }
            TimeScaling::Trapezoidal => {
                // Ramp for a quarter of T each end: peak speed 4/(3T).
                let (ta, v) = (0.25, 4.0 / 3.0);
                let a = v / ta;
                if u < ta {
                    (0.5 * a * u * u, a * u / t, a / (t * t))
                } else if u <= 1.0 - ta {
                    (0.5 * a * ta * ta + v * (u - ta), v / t, 0.0)
                } else {
                    let r = 1.0 - u;
                    (1.0 - 0.5 * a * r * r, a * r / t, -a / (t * t))
                }
            }
        }
    }
}
