"""trident against mink + daqp, side by side, on the same robots and workload.

What it measures. For each robot (the seed robot problems/trinal16.urdf, and
two generated 64-joint trees with 4 and 8 end effectors, tree_urdf.py), the
time of one differential-IK step in a closed loop of S steps (default 400):
every end effector's full pose tracked at the top priority, a least-velocity
term below (or, with --secondary posture, a pull toward the middle of the
joint ranges), joint position and velocity limits, dt = 0.01 s; each target a
screw about an axis through its start position, 0.1 m along it and 0.2 rad
about it over 2 s and back (quintic), from the end effectors' poses at a fixed
start configuration (trinal16: trident's IK to the paper's initial poses;
trees: q = 0, the middle of every range); q <- q + qd dt every step. The
axes are random directions from --motion-seed; the default, 2, is one where
no limit binds on any of the three robots (trident degrades no step), so the
default is free motion. Some other seeds (7, 8) ask more than the velocity
limits allow at the peak speed; that is a different workload (both sides
then lag, and trident's active set works hard).

- trident: `trident run` on a problem file written from problem.toml.in, a
  strict two-level QP (level 1 the frame tasks, level 2 the secondary term,
  the limits hard); with --trident-mode weighted, mink's formulation
  instead: one weighted QP, the secondary term at weight 1e-6 (the square
  of mink's cost, as trident weighs squared residuals and mink residuals). Its step time is what trident records per step in
  trajectory.csv: the wall time of `resolver.step` (its forward kinematics,
  tasks, limits and solve), nothing of the process or the file output.
- mink + daqp: mink_loop.py in a fresh Python process per run, as trident
  runs in a fresh process: FrameTask per end effector (costs 1), DampingTask
  (or PostureTask) with cost 1e-3 as the low priority in mink's one weighted
  QP, ConfigurationLimit and VelocityLimit; on its clock
  `configuration.update(q)` and `solve_ik(..., solver="daqp")`.

Both sides solve the same control law to first order (trident: feed-forward
twist plus pose feedback at gain 1/dt; mink: gain 1 toward the target of the
next step), see the same URDF (checked: forward kinematics of trident and
MuJoCo agree at the start) and have the same limits (acceleration limits,
which mink cannot hold, are removed from the seed robot's URDF for both).
Each robot runs N pairs (default 5), trident then mink, then mink then
trident, and so on, so slow spells of a shared machine fall on both. Both run
single-threaded (OMP/OPENBLAS/MKL/RAYON_NUM_THREADS=1).

Run (from the repository root, with the venv of mink, daqp and numpy):

    nice -n 19 /tmp/peers-venv/bin/python benches/peers/compare.py \\
        --trident target/release/trident [--repeats N] [--steps S] [--json FILE]

It prints, per robot, each library's median and p99 step time (the median
over the runs, and their range), the ratio mink/trident of the medians of
each pair (min, median, max over the pairs) and of the p99s, both sides'
largest tracking error and limit excess (worst over the runs), the steps
trident reports degraded or failed and those where mink's QP found no
solution (all runs together), and the machine (cores, CPU, load
average before and after). Run folders stay in --work (default a new folder
under /tmp).

What to conclude: how long each library takes for this step on this machine,
and their ratio, with its spread over interleaved pairs. What not to: mink
is Python around C (MuJoCo, daqp), and most of its step is building the QP
in Python and numpy (task errors, Jacobians, the stacked Hessian), not
daqp's solve, so the ratio is of the libraries as a user calls them, not of
the QP solvers' algorithms; mink solves one weighted QP where trident
solves a strict hierarchy, so their answers agree to the tracking errors
printed, not bit for bit; wall-clock p99s on a shared machine are the
scheduler's as much as the solvers'; one workload in free motion says
nothing about steps where many bounds are active.
"""

import argparse
import csv
import json
import math
import os
import platform
import re
import statistics
import string
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
sys.path.insert(0, str(HERE))
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
from tree_urdf import tree_urdf  # noqa: E402

DT = 0.01
HALF_PERIOD = 2.0  # s out, and as long back
DISTANCE, ANGLE = 0.1, 0.2  # m along, rad about each end effector's screw axis
MOTION_SEED = 2  # the screw axes' directions: with 2 no limit binds on any robot (free motion)
SECONDARY_COST = 1e-3  # mink's weight of the low-priority term (frame tasks: 1)
POSTURE_GAIN = 1.0  # 1/s, --secondary posture: qd ~ -K (q - mid) on both sides
THREADS_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "RAYON_NUM_THREADS")}

ROBOTS = {
    "trinal16": {"urdf": REPO / "problems" / "trinal16.urdf", "start_from": REPO / "problems" / "trinal16.toml"},
    "tree64x4": {"tree": (4, 4, 15, 1)},
    "tree64x8": {"tree": (8, 8, 7, 1)},
}
MUJOCO_COMPILER = '<mujoco><compiler fusestatic="false" discardvisual="true"/></mujoco>'


def quantile(xs, q):
    """A run's step-time quantile by trident's rule (summary.json): the sorted
    sample at (n - 1) q rounded half away from zero, as Rust's f64::round."""
    s = sorted(xs)
    return s[math.floor((len(s) - 1) * q + 0.5)]


def median(xs):
    """Over runs or pairs: the ordinary median."""
    return statistics.median(xs)


def run_json(cmd):
    out = subprocess.run([str(c) for c in cmd], capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))}: exit {out.returncode}\n{out.stderr}")
    return json.loads(out.stdout)


def machine():
    model = "unknown"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"nproc": os.cpu_count(), "cpu": model, "platform": platform.platform(), "python": platform.python_version()}


def versions(trident):
    import daqp  # noqa: F401
    import mink
    import mujoco
    from importlib.metadata import version

    out = subprocess.run([trident, "--version"], capture_output=True, text=True)
    return {
        "trident": out.stdout.strip().removeprefix("trident ") or "unknown",
        "mink": getattr(mink, "__version__", None) or version("mink"),
        "daqp": version("daqp"),
        "mujoco": mujoco.__version__,
        "qpsolvers": version("qpsolvers"),
        "numpy": np.__version__,
    }


# --- one robot's set-up, shared by every run -------------------------------------------------


def prepare(name, cfg, trident, work, steps, secondary, motion_seed=MOTION_SEED, mode="strict"):
    """Writes the robot's URDF, trident's problem file and mink's spec into
    work/name/; checks that trident and MuJoCo see the same robot."""
    import mujoco

    folder = work / name
    folder.mkdir(parents=True, exist_ok=True)
    if "tree" in cfg:
        text, effectors = tree_urdf(*cfg["tree"])
    else:
        text = cfg["urdf"].read_text()
        effectors = None
    # mink cannot hold acceleration limits; drop them for both (URDF 1.2 attribute).
    text = re.sub(r'\s+acceleration="[^"]*"', "", text)
    # MuJoCo fuses links on fixed joints into their parent unless told not to;
    # the end effectors are such links. trident ignores the element.
    text = re.sub(r"(<robot\b[^>]*>)", r"\1" + MUJOCO_COMPILER, text, count=1)
    urdf = folder / f"{name}.urdf"
    urdf.write_text(text)

    listing = run_json([trident, "joints", urdf, "--json"])
    joints = listing["joints"]
    names = [j["name"] for j in joints]
    if effectors is None:  # the seed robot: its tool frames
        effectors = [f for f in listing["frames"] if re.fullmatch(r"E\d+", f) and f != "E1"]
    lower = [j["lower"] for j in joints]
    upper = [j["upper"] for j in joints]
    velocity = [j["velocity"] for j in joints]
    if any(x is None for x in lower + upper):
        raise SystemExit(f"{name}: every joint needs position limits")

    if "start_from" in cfg:
        ik = run_json([trident, "ik", cfg["start_from"], "--json"])
        if ik["status"] != "converged":
            raise SystemExit(f"{name}: start IK {ik['status']}")
        q0 = ik["q"]
    else:
        q0 = [0.0] * len(names)
    fk_cmd = [trident, "fk", urdf, "--q", ",".join(repr(x) for x in q0), "--json"]
    for e in effectors:
        fk_cmd += ["--frame", e]
    fk = run_json(fk_cmd)["frames"]
    poses = {e: np.array(fk[e]["pose"]) for e in effectors}

    # The same robot in MuJoCo: poses at q0, and the start's distance from singularities and limits.
    model = mujoco.MjModel.from_xml_path(str(urdf))
    data = mujoco.MjData(model)
    for n, x in zip(names, q0):
        data.qpos[model.joint(n).qposadr[0]] = x
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    fk_gap, jacobians = 0.0, []
    for e in effectors:
        b = model.body(e).id
        g = np.eye(4)
        g[:3, :3], g[:3, 3] = data.xmat[b].reshape(3, 3), data.xpos[b]
        fk_gap = max(fk_gap, float(np.max(np.abs(g - poses[e]))))
        jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
        mujoco.mj_jacBody(model, data, jp, jr, b)
        jacobians.append(np.vstack([jp, jr]))
    if fk_gap > 1e-9:
        raise SystemExit(f"{name}: trident and MuJoCo disagree on the start poses by {fk_gap:.2e}")
    sigma = np.linalg.svd(np.vstack(jacobians), compute_uv=False)
    to_limit = min(min(x - lo, hi - x) for x, lo, hi in zip(q0, lower, upper))

    rng = np.random.default_rng(motion_seed)
    motions = []
    for e in effectors:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        motions.append(
            {"frame": e, "point": poses[e][:3, 3].tolist(), "axis": axis.tolist(), "angle": ANGLE, "distance": DISTANCE}
        )

    # trident's problem file: enough out-and-back cycles for `steps` steps (the
    # runner plays duration/dt + 1 steps; only the first `steps` are counted).
    cycles = math.ceil(steps * DT / (2 * HALF_PERIOD) - 1e-9)
    num = lambda v: ", ".join(repr(float(x)) for x in v)  # noqa: E731
    segments = []
    for m in motions:
        seg = []
        for sign in [1.0, -1.0] * cycles:
            seg.append(
                f'  {{ motion = "screw", point = [{num(m["point"])}], axis = [{num(m["axis"])}], '
                f"angle = {sign * ANGLE!r}, distance = {sign * DISTANCE!r}, duration = {HALF_PERIOD!r}, "
                f'scaling = "quintic" }},'
            )
        segments.append(f'[[scenario.frame]]\nframe = "{m["frame"]}"\nsegments = [\n' + "\n".join(seg) + "\n]\n")
    if secondary == "velocity":
        sec_task, sec_note = '"min_velocity"', "least velocity, qd ~ 0; mink: DampingTask"
    else:
        sec_task = f'{{ objective = "joint_centering", gain = {POSTURE_GAIN!r}, form = "full" }}'
        sec_note = "posture toward mid-range, qd ~ -K (q - mid); mink: PostureTask"
    frames = ", ".join(f'"{e}"' for e in effectors)
    problem = string.Template((HERE / "problem.toml.in").read_text()).substitute(
        robot=name,
        urdf=urdf.name,
        frames=frames,
        seed=num(q0),
        poses="\n".join(f"pose.{e} = [{', '.join('[' + num(r) + ']' for r in poses[e])}]" for e in effectors),
        gain=repr(1.0 / DT),
        mode=mode,
        weight="" if mode == "strict" else f"weight = {SECONDARY_COST**2!r}",
        secondary=sec_task,
        secondary_note=sec_note,
        dt=repr(DT),
        half=repr(HALF_PERIOD),
        segments="\n".join(segments),
    )
    (folder / "problem.toml").write_text(problem)

    spec = {
        "urdf": str(urdf),
        "effectors": effectors,
        "joints": names,
        "q0": q0,
        "lower": lower,
        "upper": upper,
        "velocity": velocity,
        "dt": DT,
        "steps": steps,
        "half_period": HALF_PERIOD,
        "motions": motions,
        "secondary": {"kind": secondary, "cost": SECONDARY_COST, "gain": POSTURE_GAIN},
    }
    (folder / "mink_spec.json").write_text(json.dumps(spec, indent=1))
    return {
        "folder": folder,
        "joints": len(names),
        "effectors": effectors,
        "names": names,
        "q0": q0,
        "lower": lower,
        "upper": upper,
        "velocity": velocity,
        "start": {"sigma_min": float(sigma[-1]), "sigma_max": float(sigma[0]), "closest_limit": to_limit},
        "fk_gap": fk_gap,
    }


# --- one run of each side ----------------------------------------------------------------------


def run_trident(trident, robot, steps, k):
    out = robot["folder"] / f"trident-{k}"
    env = {**os.environ, **THREADS_ENV}
    done = subprocess.run(
        [trident, "run", robot["folder"] / "problem.toml", "--out", out], capture_output=True, text=True, env=env
    )
    if done.returncode not in (0, 1):  # 1: a step failed; still read it
        raise SystemExit(f"trident run: exit {done.returncode}\n{done.stderr}")
    rows = list(csv.DictReader(open(out / "trajectory.csv", newline="")))[:steps]
    if len(rows) < steps:
        raise SystemExit(f"trident played {len(rows)} steps, fewer than {steps}")
    names, effectors = robot["names"], robot["effectors"]
    q_first = [float(rows[0][f"q_{n}"]) for n in names]
    if max(abs(a - b) for a, b in zip(q_first, robot["q0"])) > 1e-9:
        raise SystemExit("trident's run did not start at the start configuration")
    pos_excess = vel_excess = 0.0
    reversals, previous = 0, [0.0] * len(names)
    for r in rows:
        for j, (n, lo, hi, v) in enumerate(zip(names, robot["lower"], robot["upper"], robot["velocity"])):
            q, qd = float(r[f"q_{n}"]), float(r[f"qd_{n}"])
            nxt = q + qd * DT
            pos_excess = max(pos_excess, lo - nxt, nxt - hi)
            vel_excess = max(vel_excess, abs(qd) - v)
            reversals += qd * previous[j] < 0 and abs(qd - previous[j]) > v
            previous[j] = qd
    return {
        "step_us": [float(r["step_us"]) for r in rows],
        "max_position_error": max(float(r[f"position_error_{e}"]) for r in rows for e in effectors),
        "max_orientation_error": max(float(r[f"orientation_error_{e}"]) for r in rows for e in effectors),
        "position_excess": pos_excess,
        "velocity_excess": vel_excess,
        "degraded": sum(r["status"] == "degraded" for r in rows),
        "failures": sum(r["status"] == "failed" for r in rows),
        "reversals": reversals,
    }


def run_mink(python, robot, k):
    out = robot["folder"] / f"mink-{k}.json"
    env = {**os.environ, **THREADS_ENV}
    done = subprocess.run(
        [python, HERE / "mink_loop.py", robot["folder"] / "mink_spec.json", out], capture_output=True, text=True, env=env
    )
    if done.returncode != 0:
        raise SystemExit(f"mink_loop.py: exit {done.returncode}\n{done.stderr}")
    return json.load(open(out))


def summarize(run):
    t = run.pop("step_us")
    run["median_us"], run["p99_us"] = quantile(t, 0.5), quantile(t, 0.99)
    if "cpu_us" in run:
        c = run.pop("cpu_us")
        run["cpu_median_us"], run["cpu_p99_us"] = quantile(c, 0.5), quantile(c, 0.99)
    return run


# --- the report --------------------------------------------------------------------------------


def spread(xs, fmt="{:.1f}"):
    return f"{fmt.format(median(xs))} ({fmt.format(min(xs))}–{fmt.format(max(xs))})"


def report(name, robot, pairs, steps):
    tr = [p["trident"] for p in pairs]
    mk = [p["mink"] for p in pairs]
    ratio = [m["median_us"] / t["median_us"] for t, m in zip(tr, mk)]
    ratio99 = [m["p99_us"] / t["p99_us"] for t, m in zip(tr, mk)]
    s = robot["start"]
    lines = [
        f"## {name}: {robot['joints']} joints, end effectors {' '.join(robot['effectors'])}; "
        f"{steps} steps x {len(pairs)} pairs",
        f"start: stacked Jacobian sigma_min {s['sigma_min']:.3g} (max {s['sigma_max']:.3g}), "
        f"closest limit {s['closest_limit']:.3g}; trident/MuJoCo FK gap {robot['fk_gap']:.1e}",
        "",
        "| | median µs | p99 µs | max pos err m | max rot err rad | limit excess pos / vel "
        "| degraded+failed, all runs | velocity reversals per run |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for label, runs in (("trident", tr), ("mink + daqp", mk)):
        bad = sum(r["failures"] + r.get("degraded", 0) for r in runs)
        lines.append(
            f"| {label} | {spread([r['median_us'] for r in runs])} | {spread([r['p99_us'] for r in runs])} "
            f"| {max(r['max_position_error'] for r in runs):.2e} | {max(r['max_orientation_error'] for r in runs):.2e} "
            f"| {max(r['position_excess'] for r in runs):.1e} / {max(r['velocity_excess'] for r in runs):.1e} | {bad} "
            f"| {spread([r['reversals'] for r in runs], '{:.0f}')} |"
        )
    lines += [
        "",
        f"mink's thread CPU time per step (no preemption in it): median {spread([r['cpu_median_us'] for r in mk])}, "
        f"p99 {spread([r['cpu_p99_us'] for r in mk])} µs (trident's run has only the wall clock)",
        f"ratio mink/trident of medians, per pair: min {min(ratio):.1f}, median {median(ratio):.1f}, "
        f"max {max(ratio):.1f}; of p99s: {min(ratio99):.1f}, {median(ratio99):.1f}, {max(ratio99):.1f}",
        "",
    ]
    stats = {
        "ratio_median": {"min": min(ratio), "median": median(ratio), "max": max(ratio), "pairs": ratio},
        "ratio_p99": {"min": min(ratio99), "median": median(ratio99), "max": max(ratio99), "pairs": ratio99},
    }
    return "\n".join(lines), stats


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--trident", required=True, help="the trident binary (a release build)")
    p.add_argument("--repeats", type=int, default=5, help="pairs of runs per robot (default 5)")
    p.add_argument("--steps", type=int, default=400, help="steps per run (default 400: out and back)")
    p.add_argument("--robots", default=",".join(ROBOTS), help=f"comma-separated, of {', '.join(ROBOTS)}")
    p.add_argument("--secondary", choices=["velocity", "posture"], default="velocity")
    p.add_argument(
        "--trident-mode",
        choices=["strict", "weighted"],
        default="strict",
        help="trident's strict hierarchy (default), or mink's one weighted QP",
    )
    p.add_argument(
        "--motion-seed",
        type=int,
        default=MOTION_SEED,
        help=f"seed of the screw axes (default {MOTION_SEED}, free motion; 7 or 8 make velocity limits bind)",
    )
    p.add_argument("--python", default=sys.executable, help="the Python with mink for the mink runs")
    p.add_argument("--work", help="folder for URDFs, problem files and run outputs (default: new, under /tmp)")
    p.add_argument("--json", help="also write the results as JSON to this file")
    a = p.parse_args()
    if a.repeats < 1 or a.steps < 2:
        p.error("--repeats must be at least 1 and --steps at least 2")
    trident = str(Path(a.trident).resolve())
    robots = [r for r in a.robots.split(",") if r]
    unknown = [r for r in robots if r not in ROBOTS]
    if unknown:
        p.error(f"unknown robot {', '.join(unknown)}")
    work = Path(a.work) if a.work else Path(tempfile.mkdtemp(prefix="trident-peers-"))

    load_before = os.getloadavg()
    started = time.time()
    info = {"machine": machine(), "versions": versions(trident), "load_before": load_before}
    info["settings"] = {
        "steps": a.steps,
        "repeats": a.repeats,
        "dt": DT,
        "half_period": HALF_PERIOD,
        "distance": DISTANCE,
        "angle": ANGLE,
        "secondary": a.secondary,
        "trident_mode": a.trident_mode,
        "motion_seed": a.motion_seed,
        "secondary_cost_mink": SECONDARY_COST,
    }
    results, texts = {}, []
    for name in robots:
        robot = prepare(name, ROBOTS[name], trident, work, a.steps, a.secondary, a.motion_seed, a.trident_mode)
        pairs = []
        for k in range(a.repeats):
            order = ("trident", "mink") if k % 2 == 0 else ("mink", "trident")
            pair = {}
            for side in order:
                run = run_trident(trident, robot, a.steps, k) if side == "trident" else run_mink(a.python, robot, k)
                pair[side] = summarize(run)
            pair["first"] = order[0]
            pairs.append(pair)
            print(
                f"{name} pair {k + 1}/{a.repeats}: trident {pair['trident']['median_us']:.1f} µs, "
                f"mink {pair['mink']['median_us']:.1f} µs",
                file=sys.stderr,
            )
        text, stats = report(name, robot, pairs, a.steps)
        texts.append(text)
        robot = {k: v for k, v in robot.items() if k not in ("folder", "names", "q0", "lower", "upper", "velocity")}
        results[name] = {**robot, "pairs": pairs, **stats}
    load_after = os.getloadavg()
    info.update(load_after=load_after, seconds=round(time.time() - started, 1), work=str(work), robots=results)

    m, v = info["machine"], info["versions"]
    print(
        f"# trident ({a.trident_mode}) vs mink + daqp ({a.secondary} as the low priority), dt {DT} s, "
        "wall clock per step"
    )
    print(f"machine: {m['nproc']} cores, {m['cpu']}; load average before {' '.join(f'{x:.2f}' for x in load_before)}, "
          f"after {' '.join(f'{x:.2f}' for x in load_after)}")
    print(f"versions: {', '.join(f'{k} {x}' for k, x in v.items())}; python {m['python']}")
    print("medians and p99s: the median over the runs (their range)")
    print()
    print("\n".join(texts))
    print(f"run folders: {work}")
    if a.json:
        Path(a.json).write_text(json.dumps(info, indent=1))


if __name__ == "__main__":
    main()
