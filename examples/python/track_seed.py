"""Closed-loop tracking on the seed robot (problems/trinal16.toml), from Python.

E2 follows a 6 cm line (quintic in time, so it starts and ends at rest)
while E3 holds its pose; level 1 is both poses, level 2 the least joint
torque. 2.5 s at 100 Hz; every step must be solved and every joint within
its limits.

    python examples/python/track_seed.py        (from the repository root)
"""

from pathlib import Path

import numpy as np

import trident

ROOT = Path(__file__).resolve().parents[2]


def quintic(u):
    """s(u) and ds/du of the quintic from rest to rest, u in [0, 1]."""
    u = min(max(u, 0.0), 1.0)
    return u**3 * (10 - 15 * u + 6 * u * u), 30 * u * u * (1 - u) ** 2


def main():
    model = trident.Model.from_problem(ROOT / "problems" / "trinal16.toml")
    start = model.solve_pose()  # the file's start poses, from its seed
    assert start.converged, start
    qp = trident.QpResolver(model, [["E2", "E3"], [trident.Objective("torque")]])

    dt, steps = 0.01, 250
    duration = steps * dt
    g2, g3 = model.fk(start.q, "E2"), model.fk(start.q, "E3")
    line = np.array([1.0, 0.0, -1.0]) / np.sqrt(2.0) * 0.06
    q, qd = np.array(start.q), np.zeros(model.nq)
    lo, hi, vmax = model.lower, model.upper, model.velocity
    goal2 = g2.copy()
    print(f"{'t [s]':>5} {'E2 [mm]':>10} {'E3 [mm]':>10}  status")
    for k in range(1, steps + 1):
        t = k * dt
        s, ds = quintic(t / duration)
        goal2[:3, 3] = g2[:3, 3] + line * s
        # The spatial twist of a pure translation: v = ṗ, and ω = 0, at the
        # space origin v = ṗ - ω × p = ṗ.
        twist = np.concatenate([line * ds / duration, np.zeros(3)])
        qd, result = qp.step(q, qd, {"E2": trident.Target(goal2, twist), "E3": g3}, dt)
        assert result.status is trident.Status.SOLVED, (k, result.detail)
        q = q + qd * dt  # explicit Euler, as the QP's position bounds assume
        assert np.all((lo <= q) & (q <= hi)) and np.all(np.abs(qd) <= vmax * (1 + 1e-9))
        err2 = np.linalg.norm(model.fk(q, "E2")[:3, 3] - goal2[:3, 3]) * 1e3
        err3 = np.linalg.norm(model.fk(q, "E3")[:3, 3] - g3[:3, 3]) * 1e3
        assert err2 < 0.5 and err3 < 0.5, (t, err2, err3)
        if k % 50 == 0:
            print(f"{t:>5.2f} {err2:>10.4f} {err3:>10.4f}  {result.status.value}")
    moved = model.fk(q, "E2")[:3, 3] - g2[:3, 3]
    print(f"E2 moved {np.linalg.norm(moved) * 1e3:.1f} mm; every step solved, every joint within its limits")


if __name__ == "__main__":
    main()
