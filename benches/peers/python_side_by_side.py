"""trident's Python module against mink + daqp, in one process, interleaved.

The workload of compare.py (its `prepare`, reused: the seed robot's URDF
prepared for MuJoCo, both end effectors E2 and E3, the start configuration
from trident's IK, each target a screw about an axis through its start
position, 0.1 m along it and 0.2 rad about it over 2 s and back, quintic;
dt = 0.01 s; position and velocity limits, acceleration limits removed for
both) with `--secondary posture`: a pull toward the middle of the joint
ranges at low priority (trident: level 2, joint_centering, gain 1, full
form; mink: PostureTask, cost 1e-3, in its one weighted QP). mink's side is
mink_loop.py's set-up.

Each step k (t = k dt), on both sides alike:
- outside the clock: the targets' poses at t + dt (both sides aim at the
  next step's target: mink with gain 1, trident with pose feedback at gain
  1/dt), and the tracking error at q against the target at t;
- on the clock (time.perf_counter_ns), the whole Python-side step: set the
  targets (trident: the dict of 4x4 poses; mink: FrameTask.set_target),
  solve (trident: QpResolver.step, forward kinematics included; mink:
  configuration.update(q) and solve_ik(..., solver="daqp")), integrate
  q <- q + qd dt.

Runs alternate, trident then mink, then mink then trident, for --pairs
pairs (default 5), so a slow spell of a shared machine falls on both; each
run has a fresh resolver and configuration. Printed: per side, the median
over runs of each run's median and p99 step time (with their range), the
ratio mink/trident of medians per pair, the largest tracking errors, the
worst limit excess, and the steps that were not solved.

    nice -n 19 /tmp/py-venv/bin/python benches/peers/python_side_by_side.py \\
        [--trident target/release/trident] [--pairs N] [--steps S]

(the venv: pip install mink daqp numpy, and ./python for trident; the CLI
binary only prepares the workload, as compare.py does).
"""

import os

for _k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "RAYON_NUM_THREADS"):
    os.environ[_k] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(HERE))
sys.dont_write_bytecode = True
from compare import DT, HALF_PERIOD, ROBOTS, SECONDARY_COST, machine, prepare, quantile  # noqa: E402
from mink_loop import angle_between, target  # noqa: E402


def goals(robot, spec_motions, start, t):
    """{frame: 4x4} of every end effector's target at t."""
    out = {}
    for e in robot["effectors"]:
        r, p = target(spec_motions[e], *start[e], t, HALF_PERIOD)
        g = np.eye(4)
        g[:3, :3], g[:3, 3] = r, p
        out[e] = g
    return out


def limits_excess(q_next, qd, lower, upper, vmax):
    return (
        float(np.max(np.maximum(lower - q_next, q_next - upper))),
        float(np.max(np.abs(qd) - vmax)),
    )


def run_trident(robot, steps):
    import trident

    model = trident.Model.from_problem(robot["folder"] / "problem.toml")
    resolver = trident.Resolver.from_problem(model)
    assert resolver.frames == sorted(robot["effectors"], key=model.frame_names.index), resolver.frames
    lower, upper, vmax = model.lower, model.upper, model.velocity
    q = np.array(robot["q0"], dtype=np.float64)
    qd = np.zeros(model.nq)
    start = {e: (g[:3, :3].copy(), g[:3, 3].copy()) for e, g in ((e, model.fk(q, e)) for e in robot["effectors"])}
    motions = {m["frame"]: m for m in robot["motions"]}
    times, pos_err, rot_err, pos_x, vel_x, bad = [], 0.0, 0.0, 0.0, 0.0, 0
    for k in range(steps):
        t = k * DT
        now = goals(robot, motions, start, t)
        for e, g in now.items():
            pose = model.fk(q, e)
            pos_err = max(pos_err, float(np.linalg.norm(g[:3, 3] - pose[:3, 3])))
            rot_err = max(rot_err, angle_between(g[:3, :3], pose[:3, :3]))
        nxt = goals(robot, motions, start, t + DT)
        t0 = time.perf_counter_ns()
        targets = {e: nxt[e] for e in robot["effectors"]}
        qd, result = resolver.step(q, qd, targets, DT)
        q_next = q + qd * DT
        t1 = time.perf_counter_ns()
        times.append((t1 - t0) / 1e3)
        px, vx = limits_excess(q_next, qd, lower, upper, vmax)
        pos_x, vel_x = max(pos_x, px), max(vel_x, vx)
        bad += result.status is not trident.Status.SOLVED
        q = q_next
    return times, pos_err, rot_err, pos_x, vel_x, bad


def run_mink(robot, steps):
    import mink
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(robot["folder"] / "trinal16.urdf"))
    names = robot["names"]
    adr = np.array([model.joint(n).qposadr[0] for n in names])
    dof = np.array([model.joint(n).dofadr[0] for n in names])
    lower, upper, vmax = (np.empty(model.nv) for _ in range(3))
    lower[dof], upper[dof], vmax[dof] = robot["lower"], robot["upper"], robot["velocity"]
    q = np.zeros(model.nq)
    q[adr] = robot["q0"]
    configuration = mink.Configuration(model, q)
    effectors = robot["effectors"]
    frame_tasks = [mink.FrameTask(e, "body", position_cost=1.0, orientation_cost=1.0, gain=1.0) for e in effectors]
    posture = mink.PostureTask(model, cost=SECONDARY_COST, gain=1.0 * DT)
    mid = np.zeros(model.nq)
    mid[adr] = 0.5 * (np.asarray(robot["lower"]) + np.asarray(robot["upper"]))
    posture.set_target(mid)
    tasks = [*frame_tasks, posture]
    limits = [mink.ConfigurationLimit(model), mink.VelocityLimit(model, dict(zip(names, robot["velocity"])))]
    bodies = [model.body(e).id for e in effectors]
    data = configuration.data
    start = {e: (data.xmat[b].reshape(3, 3).copy(), data.xpos[b].copy()) for e, b in zip(effectors, bodies)}
    motions = {m["frame"]: m for m in robot["motions"]}
    times, pos_err, rot_err, pos_x, vel_x, bad = [], 0.0, 0.0, 0.0, 0.0, 0
    for k in range(steps):
        t = k * DT
        now = goals(robot, motions, start, t)
        for e, b in zip(effectors, bodies):
            g = now[e]
            pos_err = max(pos_err, float(np.linalg.norm(g[:3, 3] - data.xpos[b])))
            rot_err = max(rot_err, angle_between(g[:3, :3], data.xmat[b].reshape(3, 3)))
        nxt = goals(robot, motions, start, t + DT)
        t0 = time.perf_counter_ns()
        for e, task in zip(effectors, frame_tasks):
            g = nxt[e]
            task.set_target(mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(g[:3, :3]), g[:3, 3]))
        configuration.update(q)
        try:
            v = mink.solve_ik(configuration, tasks, DT, solver="daqp", limits=limits)
        except mink.NoSolutionFound:
            v = None
            bad += 1
        if v is None:
            v = np.zeros(model.nv)
        q_next = q + v * DT  # hinge and slide joints only: mj_integratePos is this sum
        t1 = time.perf_counter_ns()
        times.append((t1 - t0) / 1e3)
        px, vx = limits_excess(q_next, v, lower, upper, vmax)
        pos_x, vel_x = max(pos_x, px), max(vel_x, vx)
        q = q_next
    configuration.update(q)
    return times, pos_err, rot_err, pos_x, vel_x, bad


def spread(xs):
    return f"{statistics.median(xs):.1f} ({min(xs):.1f}–{max(xs):.1f})"


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trident", default=str(REPO / "target" / "release" / "trident"), help="the CLI, to prepare")
    p.add_argument("--pairs", type=int, default=5)
    p.add_argument("--steps", type=int, default=400, help="steps per run (default 400: out and back)")
    a = p.parse_args()
    if a.pairs < 1 or a.steps < 2:
        p.error("--pairs must be at least 1 and --steps at least 2")
    import daqp  # noqa: F401
    import mink
    import trident
    from importlib.metadata import version

    work = Path(tempfile.mkdtemp(prefix="trident-py-peers-"))
    base = prepare("trinal16", ROBOTS["trinal16"], str(Path(a.trident).resolve()), work, a.steps, "posture")
    spec = __import__("json").loads((base["folder"] / "mink_spec.json").read_text())
    robot = {**base, "motions": spec["motions"]}
    load_before = os.getloadavg()
    results = {"trident": [], "mink": []}
    for k in range(a.pairs):
        order = ("trident", "mink") if k % 2 == 0 else ("mink", "trident")
        for side in order:
            runs = run_trident if side == "trident" else run_mink
            results[side].append(runs(robot, a.steps))
        tr, mk = results["trident"][-1][0], results["mink"][-1][0]
        print(f"pair {k + 1}/{a.pairs}: trident {quantile(tr, 0.5):.1f} µs, mink {quantile(mk, 0.5):.1f} µs",
              file=sys.stderr)
    load_after = os.getloadavg()
    m = machine()
    print(f"# trident (Python module) vs mink + daqp, one process, {a.pairs} interleaved pairs of {a.steps} steps")
    print(f"machine: {m['nproc']} cores, {m['cpu']}; load average before "
          f"{' '.join(f'{x:.2f}' for x in load_before)}, after {' '.join(f'{x:.2f}' for x in load_after)}")
    print(f"versions: trident {trident.__version__}, mink {version('mink')}, daqp {version('daqp')}, "
          f"numpy {np.__version__}, python {m['python']}")
    print("workload: trinal16.urdf, E2 and E3 full pose, posture toward mid-range at low priority, "
          "position and velocity limits, dt 0.01 s, screws 0.1 m / 0.2 rad over 2 s and back")
    print("step = set targets + solve + integrate, wall clock; median over runs (range)")
    print()
    print("| | median µs | p99 µs | max pos err m | max rot err rad | limit excess pos / vel | not solved |")
    print("|---|---|---|---|---|---|---|")
    for side, label in (("trident", "trident (Python)"), ("mink", "mink + daqp")):
        runs = results[side]
        med = [quantile(r[0], 0.5) for r in runs]
        p99 = [quantile(r[0], 0.99) for r in runs]
        print(f"| {label} | {spread(med)} | {spread(p99)} | {max(r[1] for r in runs):.2e} "
              f"| {max(r[2] for r in runs):.2e} | {max(0.0, max(r[3] for r in runs)):.1e} / "
              f"{max(0.0, max(r[4] for r in runs)):.1e} | {sum(r[5] for r in runs)} |")
    ratio = [quantile(m_[0], 0.5) / quantile(t_[0], 0.5) for t_, m_ in zip(results["trident"], results["mink"])]
    ratio99 = [quantile(m_[0], 0.99) / quantile(t_[0], 0.99) for t_, m_ in zip(results["trident"], results["mink"])]
    print()
    print(f"ratio mink/trident of medians, per pair: min {min(ratio):.1f}, median {statistics.median(ratio):.1f}, "
          f"max {max(ratio):.1f}; of p99s: {min(ratio99):.1f}, {statistics.median(ratio99):.1f}, {max(ratio99):.1f}")
    print(f"work folder: {work}")
    _ = mink


if __name__ == "__main__":
    main()
