"""The Python bindings against the Rust CLI (the same core, another door):
kinematics, dynamics and steps must agree to rounding; bad input must raise
the right exception with the library's message; the QP's limits must hold
in a closed loop."""

import json
import math
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import trident

REPO = Path(__file__).resolve().parents[2]
SEED = REPO / "problems" / "trinal16.toml"
# tests/python.rs passes the binary cargo built; by hand, the release build.
TRIDENT = os.environ.get("TRIDENT_BIN", str(REPO / "target" / "release" / "trident"))


def cli(*args):
    out = subprocess.run([TRIDENT, *map(str, args)], capture_output=True, text=True, cwd=REPO)
    assert out.returncode in (0, 1), out.stderr
    return json.loads(out.stdout)


def numbers(v):
    return ",".join(repr(float(x)) for x in v)


@pytest.fixture(scope="module")
def model():
    return trident.Model.from_problem(SEED)


@pytest.fixture(scope="module")
def start(model):
    s = model.solve_pose()
    assert s.converged, s
    return np.array(s.q)


def adjoint(g):
    r, p = g[:3, :3], g[:3, 3]
    hat = np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    a = np.zeros((6, 6))
    a[:3, :3], a[:3, 3:], a[3:, 3:] = r, hat @ r, r
    return a


def test_model_lists_joints_limits_and_frames(model):
    listing = cli("joints", SEED, "--json")
    assert model.joint_names == [j["name"] for j in listing["joints"]]
    assert model.frame_names == listing["frames"]
    assert model.nq == 16
    np.testing.assert_array_equal(model.lower, [j["lower"] for j in listing["joints"]])
    np.testing.assert_array_equal(model.upper, [j["upper"] for j in listing["joints"]])
    np.testing.assert_array_equal(model.velocity, [j["velocity"] for j in listing["joints"]])
    assert model.lower.dtype == np.float64


def test_fk_and_jacobians_match_the_cli(model, start):
    q = start + 0.05 * np.sin(np.arange(model.nq))
    out = cli("fk", SEED, "--q", numbers(q), "--json")["frames"]
    assert set(out) == set(model.frame_names)
    every = model.fk(q)
    for name, f in out.items():
        g = model.fk(q, name)
        assert g.shape == (4, 4) and g.dtype == np.float64
        np.testing.assert_allclose(g, np.array(f["pose"]), atol=1e-12)
        np.testing.assert_array_equal(every[name], g)
        js = model.spatial_jacobian(q, name)
        assert js.shape == (6, model.nq)
        np.testing.assert_allclose(js, np.array(f["jacobian"]), atol=1e-12)
        # Body Jacobian: Ad(g⁻¹) J_s.
        np.testing.assert_allclose(model.body_jacobian(q, name), adjoint(np.linalg.inv(g)) @ js, atol=1e-12)
        w = math.sqrt(max(np.linalg.det(js @ js.T), 0.0))
        assert model.manipulability(q, name) == pytest.approx(w, rel=1e-9, abs=1e-12)


def test_dynamics_match_the_cli(model, start):
    qd = 0.1 * np.cos(np.arange(model.nq))
    out = cli("dyn", SEED, "--q", numbers(start), "--qd", numbers(qd), "--json")
    np.testing.assert_allclose(model.mass_matrix(start), np.array(out["mass_matrix"]), atol=1e-12)
    np.testing.assert_allclose(model.bias(start, qd), np.array(out["bias"]), atol=1e-12)
    np.testing.assert_allclose(model.gravity(start), np.array(out["gravity"]), atol=1e-12)


def pose_arg(g):
    return numbers(g.reshape(-1))


@pytest.mark.parametrize("kind", ["unified", "qp"])
def test_a_step_equals_the_cli_step(model, start, kind):
    qd_prev = 0.01 * np.sin(np.arange(model.nq) + 1.0)
    g2 = model.fk(start, "E2")
    g2[:3, 3] += [0.001, -0.0005, 0.0008]
    g3 = model.fk(start, "E3")
    twist = np.array([0.01, 0.0, 0.0, 0.0, 0.0, 0.05])
    out = cli(
        "step", SEED, "--q", numbers(start), "--qd", numbers(qd_prev),
        "--twist", f"E2={numbers(twist)}", "--target", f"E2={pose_arg(g2)}", "--target", f"E3={pose_arg(g3)}",
        "--resolver", kind, "--dt", "0.01", "--json",
    )  # fmt: skip
    if kind == "qp":
        r = trident.QpResolver(model, frames=["E2", "E3"])
    else:
        r = trident.UnifiedResolver(model, ["E2", "E3"])
    targets = {"E2": trident.Target(g2, twist), "E3": g3}
    qd, result = r.step(start, qd_prev, targets, 0.01)
    assert qd.dtype == np.float64 and qd.shape == (model.nq,)
    np.testing.assert_allclose(qd, out["qd"], rtol=0, atol=1e-12)
    assert result.status.value == out["status"]
    assert result.detail == out["detail"]
    np.testing.assert_array_equal(result.qd, qd)
    if kind == "qp":
        report = result.report
        assert [level["tasks"] for level in report["levels"]] == [level["tasks"] for level in out["levels"]]
        assert [(a["joint"], a["bound"]) for a in report["active"]] == [(a["joint"], a["bound"]) for a in out["active"]]
        assert report["used_qp"] == out["used_qp"]
    else:
        assert result.report is None


def test_status_enum_solved_degraded_failed(model, start):
    # The README's step from rest: the acceleration bounds keep level 1 from being met.
    q = [0, 0, 0, 0, 0, 0, 0, 0, 1.57, -1, -1.57, 0, 0, -1.57, 1, 1.57]
    twist = {"E2": trident.Target(twist=[0.01, 0, 0, 0, 0, 0.1]), "E3": trident.Target(twist=np.zeros(6))}
    qp = trident.QpResolver(model, frames=["E2", "E3"])
    _, degraded = qp.step(q, np.zeros(16), twist, 0.01)
    assert degraded.status is trident.Status.DEGRADED
    assert (degraded.level, degraded.cause) == (1, "limits")
    assert degraded.detail.startswith("degraded: level 1 cannot be met within the hard limits")
    assert degraded.reason is None
    small = {"E2": trident.Target(twist=[0.001, 0, 0, 0, 0, 0.01]), "E3": trident.Target(twist=np.zeros(6))}
    _, solved = qp.step(q, np.zeros(16), small, 0.01)
    assert solved.status is trident.Status.SOLVED and solved.level is None and solved.cause is None
    # The wrist resolver needs a pose for every target: a failed step, qd zero.
    wrist = trident.WristResolver(model, ["E2", "E3"])
    qd, failed = wrist.step(start, np.zeros(16), {"E2": model.fk(start, "E2"), "E3": trident.Target()}, 0.01)
    assert failed.status is trident.Status.FAILED
    assert failed.reason == "missing_pose"
    assert failed.detail == "failed: frame `E3` needs a target pose"
    assert not qd.any()
    assert [s.value for s in trident.Status] == ["solved", "degraded", "failed"]


def test_bad_input_raises_with_the_message(model, start, tmp_path):
    g = {"E2": model.fk(start, "E2"), "E3": model.fk(start, "E3")}
    qp = trident.QpResolver(model, [["E2", "E3"]])
    with pytest.raises(trident.InvalidArgument, match=r"^q has 3 values; expected 16$"):
        model.fk([0.0, 1.0, 2.0])
    with pytest.raises(trident.InvalidArgument, match=r"q\[4\] is NaN"):
        model.spatial_jacobian(np.where(np.arange(16) == 4, np.nan, 0.0), "E2")
    with pytest.raises(trident.InvalidArgument, match=r"qd_prev\[0\] is inf"):
        qp.step(start, np.full(16, np.inf), g, 0.01)
    with pytest.raises(trident.InvalidArgument, match="unknown frame `E9`; frames are W2, E2, W3, E3"):
        model.fk(start, "E9")
    with pytest.raises(trident.InvalidArgument, match="unknown frame `E9`; frames are W2, E2, W3, E3"):
        qp.step(start, np.zeros(16), {"E9": g["E2"]}, 0.01)
    with pytest.raises(trident.InvalidArgument, match="frame `W2` is not a task of this resolver; it tracks E2, E3"):
        qp.step(start, np.zeros(16), {"W2": g["E2"]}, 0.01)
    with pytest.raises(trident.InvalidArgument, match="dt must be finite and positive, got -0.01"):
        qp.step(start, np.zeros(16), g, -0.01)
    with pytest.raises(trident.InvalidArgument, match="must be a 4x4 matrix"):
        qp.step(start, np.zeros(16), {"E2": np.eye(3)}, 0.01)
    bent = g["E2"].copy()
    bent[0, 0] = 2.0
    with pytest.raises(trident.InvalidArgument, match="not orthonormal"):
        qp.step(start, np.zeros(16), {"E2": bent}, 0.01)
    with pytest.raises(trident.InvalidArgument, match="1-D sequence"):
        model.fk("not numbers")
    with pytest.raises(trident.InvalidArgument, match="twist has 5 values"):
        trident.Target(twist=[0, 0, 0, 0, 0])
    with pytest.raises(trident.ResolverError, match="unknown objective `torq`"):
        trident.QpResolver(model, [["E2"], [trident.Objective("torq")]])
    with pytest.raises(trident.ResolverError, match="resolver.gain: must be finite and positive"):
        trident.QpResolver(model, [["E2"]], gain=-1.0)
    with pytest.raises(trident.InvalidArgument, match="unknown key `gian`"):
        trident.QpResolver(model, [[{"frame": "E2", "gian": 3.0}]])
    with pytest.raises(trident.InvalidArgument, match="no joint `j99`"):
        trident.QpResolver(model, [["E2"]], locked=["j99"])
    with pytest.raises(trident.ResolverError, match="the unified resolver cannot lock a joint; the QP resolver can"):
        trident.UnifiedResolver(model, ["E2"]).lock("j3")
    # A malformed problem file: the message places it, file:line:col.
    bad = tmp_path / "bad.toml"
    bad.write_text(SEED.read_text().replace("lower = -1.0", "lower = 2.0", 1))
    with pytest.raises(trident.ProblemFileError, match=rf"^{bad}:\d+:\d+: robot\.branch\[0\]\.joint\[0\]"):
        trident.Model.from_problem(bad)
    broken = tmp_path / "broken.urdf"
    broken.write_text('<robot name="r">\n  <link name="a">\n</robot>\n')
    with pytest.raises(trident.UrdfError, match=rf"^{broken}:\d+"):
        trident.Model.from_urdf(broken)
    with pytest.raises(trident.ProblemFileError, match="cannot read"):
        trident.Model.from_problem(tmp_path / "missing.toml")
    assert issubclass(trident.InvalidArgument, trident.TridentError)


def test_qp_closed_loop_holds_velocity_and_position_limits(model, start):
    """E2 asked to move 0.3 m in 0.5 s, faster than the joints can: the QP
    lags (degraded) but never exceeds a velocity or position limit."""
    dt, steps = 0.01, 100
    qp = trident.QpResolver(
        model,
        [trident.Level(["E2", "E3"]), trident.Level(trident.PostureTask(gain=1.0))],
        gain=10.0,
    )
    g2, g3 = model.fk(start, "E2"), model.fk(start, "E3")
    q, qd = start.copy(), np.zeros(model.nq)
    v, lo, hi = model.velocity, model.lower, model.upper
    bound_hit = degraded = 0
    for k in range(1, steps + 1):
        goal = g2.copy()
        goal[:3, 3] += [0.3 * min(1.0, k * dt / 0.5), 0.0, 0.0]
        qd, result = qp.step(q, qd, {"E2": goal, "E3": g3}, dt)
        assert result.status is not trident.Status.FAILED, result.detail
        assert np.all(np.abs(qd) <= v * (1 + 1e-9)), (k, qd, v)
        q = q + qd * dt
        assert np.all((lo - 1e-12 <= q) & (q <= hi + 1e-12))
        bound_hit += bool(result.report["active"])
        degraded += result.status is trident.Status.DEGRADED
    # The workload must make the limits bind, or the test says nothing.
    assert bound_hit > 10 and degraded > 10


def test_locked_joint_stays_still_and_released_joint_moves(model, start):
    g = {"E2": model.fk(start, "E2"), "E3": model.fk(start, "E3")}
    g["E2"][:3, 3] += [0.002, 0, 0]
    qp = trident.QpResolver(model, [["E2", "E3"], ["min_velocity"]], locked=["j3"])
    qd, _ = qp.step(start, np.zeros(16), g, 0.01)
    assert qd[model.joint_names.index("j3")] == 0.0
    assert qp.locked == ["j3"]
    qp.unlock("j3")
    qd, _ = qp.step(start, qd, g, 0.01)
    assert qd[model.joint_names.index("j3")] != 0.0


def test_problem_resolver_and_obstacles(model, start):
    cabinet = trident.Model.from_problem(REPO / "problems" / "cabinet.toml")
    r = trident.Resolver.from_problem(cabinet)
    assert r.kind == "qp" and r.frames == ["E2", "E3"]
    assert r.levels[0] == ["E2", "E3"]
    s = cabinet.solve_pose()
    g = {f: cabinet.fk(s.q, f) for f in ("E2", "E3")}
    _, result = r.step(s.q, np.zeros(16), g, 0.01)
    assert result.status is trident.Status.SOLVED
    assert math.isfinite(result.report["min_clearance"])
    # A ball right at E2: the dampers push it away, not towards.
    ball = trident.Sphere("ball", model.fk(start, "E2")[:3, 3] + [0.0, 0.0, 0.1], 0.02)
    with pytest.raises(trident.InvalidArgument, match="radius must be finite"):
        trident.QpResolver(cabinet, [["E2", "E3"]], obstacles=[trident.Sphere("b", [0, 0, 0], -1.0)])
    qp = trident.QpResolver(cabinet, [["E2", "E3"]], obstacles=[ball])
    _, result = qp.step(s.q, np.zeros(16), g, 0.01)
    assert result.report["min_clearance"] <= r.step(s.q, np.zeros(16), g, 0.01)[1].report["min_clearance"]


def test_urdf_model_matches_the_cli():
    urdf = REPO / "tests" / "urdf" / "dual_arm.urdf"
    m = trident.Model.from_urdf(urdf)
    listing = cli("joints", urdf, "--json")
    assert m.joint_names == [j["name"] for j in listing["joints"]]
    q = 0.1 * np.ones(m.nq)
    out = cli("fk", urdf, "--q", numbers(q), "--frame", "left_tool", "--json")["frames"]["left_tool"]
    np.testing.assert_allclose(m.fk(q, "left_tool"), np.array(out["pose"]), atol=1e-12)
    np.testing.assert_allclose(m.spatial_jacobian(q, "left_tool"), np.array(out["jacobian"]), atol=1e-12)
    with pytest.raises(trident.UrdfError, match="joint_order"):
        trident.Model.from_urdf(urdf, joint_order=["no_such_joint"])


def test_urdf_mimic_joints_are_coupled_unless_asked_otherwise():
    urdf = REPO / "tests" / "urdf" / "gripper.urdf"
    coupled = trident.Model.from_urdf(urdf)
    assert coupled.joint_names == ["lift", "wrist", "left_finger_joint", "index_joint", "thumb_tip_joint"]
    assert trident.Model.from_urdf(urdf, mimic="independent").nq == 7


def test_a_urdf_robot_floats_on_its_root_link():
    urdf = REPO / "tests" / "urdf" / "dual_arm.urdf"
    fixed = trident.Model.from_urdf(urdf)
    floating = trident.Model.from_urdf(urdf, floating_base={"linear": 0.5, "angular": 0.25, "mass": 3.0})
    assert floating.nq == fixed.nq + 6
    assert floating.joint_names[:6] == ["base_link_x", "base_link_y", "base_link_z", "base_link_yaw",
                                        "base_link_pitch", "base_link_roll"]
    with pytest.raises(trident.InvalidArgument, match="no key \"lineal\""):
        trident.Model.from_urdf(urdf, floating_base={"lineal": 1.0})
    with pytest.raises(trident.UrdfError, match="finite and positive"):
        trident.Model.from_urdf(urdf, floating_base={"angular": 0.0})
    with pytest.raises(ValueError, match="coupled"):
        trident.Model.from_urdf(urdf, mimic="loose")


def test_run_returns_the_summary(tmp_path):
    out = tmp_path / "cabinet"
    summary = trident.run(REPO / "problems" / "cabinet.toml", out=out)
    assert summary == json.loads((out / "summary.json").read_text())
    metrics = summary["metrics"]
    assert metrics["steps"]["total"] == 2001 and metrics["steps"]["failed"] == 0
    assert metrics["violations"]["velocity"]["count"] == 0
    assert metrics["frames"]["E2"]["max_position_error"] < 1e-4
    with pytest.raises(trident.RunError, match="no \\[scenario\\]"):
        trident.run(SEED, out=tmp_path / "seed")


def test_steps_run_in_threads(model, start):
    """The GIL is released during a step: two threads, each its own resolver, agree with one thread."""
    g = {"E2": model.fk(start, "E2"), "E3": model.fk(start, "E3")}
    g["E2"][:3, 3] += [0.001, 0, 0]
    want, _ = trident.QpResolver(model, [["E2", "E3"]]).step(start, np.zeros(16), g, 0.01)
    got = {}

    def work(k):
        r = trident.QpResolver(model, [["E2", "E3"]])
        for _ in range(200):
            got[k], _ = r.step(start, np.zeros(16), g, 0.01)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(2):
        np.testing.assert_array_equal(got[k], want)


def rss_kib():
    """The process's resident set now (Linux), in KiB."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


@pytest.mark.skipif(not Path("/proc/self/statm").exists(), reason="reads /proc")
def test_a_hundred_thousand_steps_do_not_grow_memory(model, start):
    # The step's own buffers are set up once; each step makes one numpy array
    # (θ̇) and its result, freed when dropped. A leak of either, 100 bytes a
    # step, would add about 9 MiB over the 90,000 steps after the warm-up.
    import tracemalloc

    qp = trident.QpResolver(model, [["E2", "E3"], [trident.Objective("torque")]])
    targets = {"E2": model.fk(start, "E2"), "E3": model.fk(start, "E3")}
    q, qd = start.copy(), np.zeros(model.nq)
    for _ in range(10_000):
        qd, result = qp.step(q, qd, targets, 0.01)
    tracemalloc.start()
    before, traced = rss_kib(), tracemalloc.take_snapshot()
    for _ in range(90_000):
        qd, result = qp.step(q, qd, targets, 0.01)
    grown = rss_kib() - before
    python_grown = sum(s.size_diff for s in tracemalloc.take_snapshot().compare_to(traced, "filename"))
    tracemalloc.stop()
    assert result.status is trident.Status.SOLVED, result.detail
    assert grown < 1024, f"resident set grew {grown} KiB over 90,000 steps"
    assert python_grown < 64 * 1024, f"Python's heap grew {python_grown} bytes over 90,000 steps"


@pytest.mark.parametrize("script", ["track_seed.py", "track_urdf.py", "sweep_plot.py"])
def test_the_examples_run(script, tmp_path):
    # Each example asserts what it shows; the sweep writes into tmp_path.
    args = [str(tmp_path / "sweep")] if script == "sweep_plot.py" else []
    out = subprocess.run(
        [sys.executable, str(REPO / "examples" / "python" / script), *args],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout + out.stderr


def test_compare_returns_each_variant_and_the_table(tmp_path):
    problem = tmp_path / "short.toml"
    problem.write_text(
        f'include = "{REPO / "problems" / "cabinet_compare.toml"}"\n\n[scenario]\ndt = 0.01\n\n'
        '[[scenario.frame]]\nframe = "E2"\nsegments = [{ motion = "hold", duration = 0.3 }]\n\n'
        '[[scenario.frame]]\nframe = "E3"\nsegments = [{ motion = "line", by = [0.0, 0.0, 0.01], duration = 0.3 }]\n'
    )
    out = tmp_path / "out"
    done = trident.compare(problem, out=out)
    names = [v["name"] for v in done["variants"]]
    assert len(names) == 7 and names[0].startswith("unified"), names
    for v in done["variants"]:
        assert v["metrics"]["steps"]["total"] == 31, v["name"]
    assert done["markdown"].count("\n") >= 2 + 7 - 1 and names[-1] in done["markdown"]
    assert (out / "compare.csv").exists() and (out / "compare.md").read_text() == done["markdown"]
    with pytest.raises(trident.ProblemFileError, match="short.toml"):
        problem.write_text(problem.read_text() + "\n[[compare]]\nname = 1\n")
        trident.compare(problem, out=out)


def test_a_required_level_below_the_first_is_judged(model, start):
    """A posture at level 2 that level 1 leaves too few directions for: only
    when required does it make the step degraded, by "priority" (level 2)."""
    g = {"E2": model.fk(start, "E2"), "E3": model.fk(start, "E3")}
    posture = trident.PostureTask(q=list(start + 0.1), gain=1e-3)
    for required, status in [(None, trident.Status.SOLVED), (True, trident.Status.DEGRADED)]:
        qp = trident.QpResolver(model, [["E2", "E3"], trident.Level(posture, required=required)])
        qd, result = qp.step(start, np.zeros(16), g, 0.01)
        assert result.status is status, result.detail
    assert (result.level, result.cause) == (2, "priority")
    assert "level 2" in result.detail and not result.report["active"]
