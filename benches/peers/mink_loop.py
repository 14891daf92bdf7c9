"""mink + daqp's side of benches/peers/compare.py: one closed-loop run.

    python mink_loop.py SPEC.json OUT.json

compare.py writes SPEC (the robot's URDF, prepared for MuJoCo, its end
effectors, joint names in trident's order, the start configuration, the
limits, dt, the number of steps, each end effector's screw motion and the
secondary term) and starts this script once per run, in a fresh process, as it
starts trident once per run. Each step k (t = k dt):

1. outside the clock: every FrameTask's target is set to the pose the
   target reaches at t + dt (mink's gain 1 then corrects all the error in one
   step, which is trident's feed-forward twist plus pose feedback at gain
   1/dt, to first order);
2. on the clock (time.perf_counter_ns): `configuration.update(q)` (forward
   kinematics, which trident's step does too) and `mink.solve_ik(...,
   solver="daqp")`: the tasks' errors and Jacobians, the limits' rows, the QP
   built and solved through qpsolvers;
3. outside the clock: the tracking error at q against the target at t (what
   trident's trajectory.csv records), then q <- q + v dt.

OUT holds the step times (µs, wall clock; and the thread's CPU time over the
same span, which leaves out time the scheduler gave other processes), the largest tracking errors, the worst limit
excess and the number of steps where the QP found no solution.
"""

import json
import sys
import time

import mink
import mujoco
import numpy as np


def quintic(u):
    u = min(max(u, 0.0), 1.0)
    return u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)


def profile(t, half):
    """s(t) of the out-and-back motion: 0 -> 1 over `half` s, back to 0 over the
    next `half`, repeated; quintic, as trident's segments."""
    tau = t % (2.0 * half)
    return quintic(tau / half) if tau < half else 1.0 - quintic((tau - half) / half)


def rotation(axis, angle):
    a = np.asarray(axis, float)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def target(motion, start_rotation, start_position, t, half):
    """The screw about the axis through the start position: turned by angle s
    and advanced by distance s along the axis."""
    s = profile(t, half)
    axis = np.asarray(motion["axis"], float)
    return rotation(axis, motion["angle"] * s) @ start_rotation, start_position + axis * motion["distance"] * s


def angle_between(r_desired, r):
    c = (np.trace(r_desired @ r.T) - 1.0) / 2.0
    return float(np.arccos(min(1.0, max(-1.0, c))))


def main():
    spec = json.load(open(sys.argv[1]))
    model = mujoco.MjModel.from_xml_path(spec["urdf"])
    names = spec["joints"]
    adr = np.array([model.joint(n).qposadr[0] for n in names])
    dof = np.array([model.joint(n).dofadr[0] for n in names])
    if model.nq != len(names) or model.nv != len(names):
        raise SystemExit(f"MuJoCo model has nq={model.nq}, nv={model.nv}; trident lists {len(names)} joints")
    lower, upper, vmax = (np.empty(model.nv) for _ in range(3))
    lower[dof], upper[dof], vmax[dof] = spec["lower"], spec["upper"], spec["velocity"]
    q = np.zeros(model.nq)
    q[adr] = spec["q0"]
    dt, steps, half = spec["dt"], spec["steps"], spec["half_period"]

    configuration = mink.Configuration(model, q)
    effectors = spec["effectors"]
    frame_tasks = [mink.FrameTask(e, "body", position_cost=1.0, orientation_cost=1.0, gain=1.0) for e in effectors]
    sec = spec["secondary"]
    if sec["kind"] == "velocity":
        secondary = mink.DampingTask(model, cost=sec["cost"])
    else:
        secondary = mink.PostureTask(model, cost=sec["cost"], gain=sec["gain"] * dt)
        mid = np.zeros(model.nq)
        mid[adr] = 0.5 * (np.asarray(spec["lower"]) + np.asarray(spec["upper"]))
        secondary.set_target(mid)
    tasks = [*frame_tasks, secondary]
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, dict(zip(names, spec["velocity"])))]

    bodies = [model.body(e).id for e in effectors]
    data = configuration.data
    start = [(data.xmat[b].reshape(3, 3).copy(), data.xpos[b].copy()) for b in bodies]
    motions = {m["frame"]: m for m in spec["motions"]}

    def goal(i, t):
        return target(motions[effectors[i]], *start[i], t, half)

    step_us, cpu_us, failures = [], [], 0
    max_pos = max_rot = pos_excess = vel_excess = 0.0
    reversals, previous = 0, np.zeros(model.nv)
    for k in range(steps):
        t = k * dt
        for i, task in enumerate(frame_tasks):
            r, p = goal(i, t + dt)
            task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(r), p))
        t0 = time.perf_counter_ns()
        c0 = time.thread_time_ns()
        configuration.update(q)
        try:
            v = mink.solve_ik(configuration, tasks, dt, solver="daqp", limits=limits)
        except mink.NoSolutionFound:
            v = None
        c1 = time.thread_time_ns()
        t1 = time.perf_counter_ns()
        step_us.append((t1 - t0) / 1e3)
        cpu_us.append((c1 - c0) / 1e3)
        for i, b in enumerate(bodies):
            r, p = goal(i, t)
            max_pos = max(max_pos, float(np.linalg.norm(p - data.xpos[b])))
            max_rot = max(max_rot, angle_between(r, data.xmat[b].reshape(3, 3)))
        if v is None:
            failures += 1
            v = np.zeros(model.nv)
        nxt = q + v * dt  # hinge and slide joints only: mj_integratePos is this sum
        pos_excess = max(pos_excess, float(np.max(np.maximum(lower - nxt, nxt - upper))))
        vel_excess = max(vel_excess, float(np.max(np.abs(v) - vmax)))
        reversals += int(np.sum((v * previous < 0) & (np.abs(v - previous) > vmax)))
        q, previous = nxt, v

    out = {
        "step_us": step_us,
        "cpu_us": cpu_us,
        "max_position_error": max_pos,
        "max_orientation_error": max_rot,
        "position_excess": max(0.0, pos_excess),
        "velocity_excess": max(0.0, vel_excess),
        "failures": failures,
        "reversals": reversals,
    }
    json.dump(out, open(sys.argv[2], "w"))


if __name__ == "__main__":
    main()
