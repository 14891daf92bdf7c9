"""The closed loop on a robot of your own: a URDF (tests/urdf/dual_arm.urdf,
two arms on a yawing torso), from Python.

The left tool draws a circle of 3 cm radius in 4 s while the right tool
holds its pose; level 1 is both tools' poses, level 2 a pull towards the
start posture. Every step must be solved and every joint within its limits.

    python examples/python/track_urdf.py        (from the repository root)
"""

from pathlib import Path

import numpy as np

import trident

ROOT = Path(__file__).resolve().parents[2]


def main():
    model = trident.Model.from_urdf(ROOT / "tests" / "urdf" / "dual_arm.urdf")
    print(f"{model.name}: {model.nq} joints ({', '.join(model.joint_names)})")
    # Elbows bent, away from the straight-arm singularity, and the arms
    # raised outwards (the roll limits are mirrored: left up, right down).
    q = np.zeros(model.nq)
    for side, roll in (("left", 0.4), ("right", -0.4)):
        q[model.joint_names.index(f"{side}_elbow")] = -1.2
        q[model.joint_names.index(f"{side}_shoulder_roll")] = roll
    assert np.all((model.lower <= q) & (q <= model.upper))
    qp = trident.QpResolver(
        model,
        [trident.Level(["left_tool", "right_tool"]), trident.Level(trident.PostureTask(gain=1.0))],
        gain=20.0,
    )
    left0, right0 = model.fk(q, "left_tool"), model.fk(q, "right_tool")
    dt, period, radius = 0.01, 4.0, 0.03
    steps = int(round(period / dt))
    lo, hi, vmax = model.lower, model.upper, model.velocity
    qd = np.zeros(model.nq)
    worst = 0.0
    goal = left0.copy()
    for k in range(1, steps + 1):
        a = 2 * np.pi * k * dt / period
        w = 2 * np.pi / period
        # A circle in the world y-z plane through the start position.
        offset = radius * np.array([0.0, np.cos(a) - 1.0, np.sin(a)])
        velocity = radius * w * np.array([0.0, -np.sin(a), np.cos(a)])
        goal[:3, 3] = left0[:3, 3] + offset
        target = trident.Target(goal, np.concatenate([velocity, np.zeros(3)]))
        qd, result = qp.step(q, qd, {"left_tool": target, "right_tool": right0}, dt)
        assert result.status is trident.Status.SOLVED, (k, result.detail)
        q = q + qd * dt
        assert np.all((lo <= q) & (q <= hi)) and np.all(np.abs(qd) <= vmax * (1 + 1e-9))
        err = np.linalg.norm(model.fk(q, "left_tool")[:3, 3] - goal[:3, 3])
        hold = np.linalg.norm(model.fk(q, "right_tool")[:3, 3] - right0[:3, 3])
        worst = max(worst, err, hold)
        if k % 100 == 0:
            print(f"t = {k * dt:.1f} s: left tool {err * 1e3:.4f} mm off its circle, right tool {hold * 1e3:.4f} mm")
    assert worst < 1e-3, worst
    print(f"circle done: worst tracking error {worst * 1e3:.4f} mm, every step solved, every joint within its limits")


if __name__ == "__main__":
    main()
