#!/usr/bin/env python3
"""An independent oracle for trident's URDF import: pinocchio.

For each URDF, at random configurations within the limits, compares
trident's `fk --json` (every link's pose and spatial Jacobian) and
`dyn --json` (mass matrix, bias C(q, q̇) q̇ + g(q), gravity torques under
Earth gravity) with pinocchio's forward kinematics, world-frame Jacobians,
CRBA, RNEA and generalized gravity. Joints are matched by name; a continuous
joint is one angle in trident and (cos, sin) in pinocchio. Mimic joints are
coupled in both (trident's default, pinocchio's `mimic=True`): the
Jacobians' columns, the mass matrix and the bias are those of the
independent joints only. The gripper fixture is checked once more with
`mimic = "independent"` in trident against pinocchio's default, and the
dual-arm fixture and the seed robot once more with the root link floating
(`floating_base`) against pinocchio's free-flyer root, through the map
between trident's (x, y, z, yaw, pitch, roll) and pinocchio's velocity
(`check_floating`), the momentum matrix and the centre of mass too (from
pinocchio's centroidal map); and the bundled free-flying run's base rates
against those the centroidal map predicts from its joints'
(`check_free_flight`).

`.ci/run` runs it after the main job. By hand, from the repository root:

    python3 -m venv /tmp/pinvenv && /tmp/pinvenv/bin/pip install pin numpy
    cargo build --release
    /tmp/pinvenv/bin/python tests/oracle/pinocchio_check.py

Then, for the collision fixtures, compares `trident bodies --json` (each
collision primitive placed at q, and the watched pairs) with pinocchio's
geometry model (`buildGeomFromUrdf`, `updateGeometryPlacements`): a sphere's
centre, a box's pose, a capsule's or cylinder's axis segment (trident's
capsule around a cylinder has the cylinder's axis and radius), and the pairs:
pinocchio's `addAllCollisionPairs` less the SRDF's (`removeCollisionPairs`)
and the adjacent joints trident leaves out. Meshes, which trident skips and
pinocchio would load, are removed from a copy both read; urdfdom, which
pinocchio reads URDF with, has no <capsule>, so pinocchio's copy has each as
the cylinder of the same axis, length and radius (placed alike).

TRIDENT names the binary (default target/release/trident); URDF paths given
as arguments replace the default pair (the dual-arm fixture, the seed robot)
and skip the collision check.
Exits 1 when a difference exceeds 1e-9 (relative to 1 + the magnitude).
"""

import csv
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib

import numpy as np
import pinocchio as pin

from common import CONFIGURATIONS, TRIDENT, numbers, relative, trident, verdict

DEFAULT_URDFS = ["tests/urdf/dual_arm.urdf", "problems/trinal16.urdf", "tests/urdf/gripper.urdf"]
# URDFs checked again with their mimic joints independent in both.
INDEPENDENT_URDFS = ["tests/urdf/gripper.urdf"]
# URDFs checked again with their root link floating in both.
FLOATING_URDFS = ["tests/urdf/dual_arm.urdf", "problems/trinal16.urdf"]
# The free-flying run whose base rates are checked against the centroidal map.
FREE_FLYING = "problems/free_flying.toml"
# (URDF, SRDF or None) whose collision models are compared.
COLLISION_FIXTURES = [
    ("tests/urdf/shapes.urdf", "tests/urdf/shapes.srdf"),
    ("tests/urdf/two_arms.urdf", None),
    ("tests/urdf/dual_arm.urdf", None),
    ("tests/urdf/gripper.urdf", None),
]
EARTH = [0.0, 0.0, -9.81]


def random_q(joints, rng):
    """A configuration within the joints' limits (and within ±π)."""
    q = []
    for j in joints:
        lo = -np.pi if j["lower"] is None else max(j["lower"], -np.pi)
        hi = np.pi if j["upper"] is None else min(j["upper"], np.pi)
        q.append(rng.uniform(lo, hi))
    return np.array(q)


def joint_index(model, joints):
    """Per trident joint: pinocchio's q index, v index and nq (2 for a
    continuous joint)."""
    out = []
    for j in joints:
        jid = model.getJointId(j["name"])
        assert jid < model.njoints, f"pinocchio has no joint {j['name']}"
        jm = model.joints[jid]
        out.append((jm.idx_q, jm.idx_v, jm.nq))
    return out


def put_angles(out, q, index):
    """trident's joint angles into pinocchio's q: (cos, sin) for a continuous joint."""
    for theta, (iq, _, nq) in zip(q, index):
        if nq == 2:
            out[iq], out[iq + 1] = np.cos(theta), np.sin(theta)
        else:
            out[iq] = theta


class Robot:
    """A URDF in both libraries, with the map between their coordinates."""

    def __init__(self, path, source=None):
        """`source` is what trident reads (default the URDF itself, whose
        mimic joints it couples); pinocchio couples them when trident does."""
        self.path = os.path.abspath(path)
        self.source = source or self.path
        listing = trident("joints", self.source)
        self.coupled = bool(listing["followers"])
        self.model = pin.buildModelFromUrdf(self.path, mimic=self.coupled)
        self.data = self.model.createData()
        self.joints = listing["joints"]
        self.links = listing["frames"]
        self.n = len(self.joints)
        assert self.n == self.model.nv, f"{self.n} joints in trident, nv = {self.model.nv} in pinocchio"
        self.index = joint_index(self.model, self.joints)
        self.perm = [iv for (_, iv, _) in self.index]  # trident joint k is pinocchio column perm[k]

    def random_q(self, rng):
        return random_q(self.joints, rng)

    def pin_q(self, q):
        out = np.zeros(self.model.nq)
        put_angles(out, q, self.index)
        return out

    def to_trident(self, m):
        """A pinocchio matrix (v order) in trident's joint order."""
        return m[np.ix_(self.perm, self.perm)] if m.ndim == 2 else m[self.perm]


def check(path, rng, independent=False):
    # The URDF as a problem file: its mimic joints independent or coupled.
    mimic = "independent" if independent else "coupled"
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(f'[robot]\nurdf = "{os.path.abspath(path)}"\nmimic = "{mimic}"\n')
        source = f.name
    robot = Robot(path, source if independent else None)
    model, data = robot.model, robot.data
    worst = {"pose": 0.0, "jacobian": 0.0, "mass_matrix": 0.0, "bias": 0.0, "gravity": 0.0}
    # The same URDF under Earth gravity, through a problem file naming it.
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(f'[robot]\nurdf = "{robot.path}"\ngravity = {EARTH}\nmimic = "{mimic}"\n')
        on_earth = f.name
    try:
        for _ in range(CONFIGURATIONS):
            q = robot.random_q(rng)
            qd = rng.uniform(-1.0, 1.0, robot.n)
            qp = robot.pin_q(q)
            vp = np.zeros(model.nv)
            vp[robot.perm] = qd

            frames_args = [a for link in robot.links for a in ("--frame", link)]
            fk = trident("fk", robot.source, "--q", numbers(q), *frames_args)
            assert fk["variables"] == [j["name"] for j in robot.joints], "fk's columns are the joints' variables"
            fk = fk["frames"]
            pin.computeJointJacobians(model, data, qp)
            pin.framesForwardKinematics(model, data, qp)
            for link in robot.links:
                fid = model.getFrameId(link, pin.FrameType.BODY)
                pose = data.oMf[fid].homogeneous
                worst["pose"] = max(worst["pose"], relative(fk[link]["pose"], pose))
                jac = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.WORLD)
                worst["jacobian"] = max(worst["jacobian"], relative(fk[link]["jacobian"], jac[:, robot.perm]))

            dyn = trident("dyn", on_earth, "--q", numbers(q), "--qd", numbers(qd))
            assert dyn["variables"] == [j["name"] for j in robot.joints], "dyn's rows are the joints' variables"
            model.gravity.linear = np.array(EARTH)
            # pinocchio 4.1's CRBA of a mimic model depends on what the data
            # held before (up to 2e-4 here): fresh data each time.
            mass = pin.crba(model, model.createData() if robot.coupled else data, qp)
            mass = np.triu(mass) + np.triu(mass, 1).T
            bias = pin.rnea(model, data, qp, vp, np.zeros(model.nv))
            gravity = pin.computeGeneralizedGravity(model, data, qp)
            worst["mass_matrix"] = max(worst["mass_matrix"], relative(dyn["mass_matrix"], robot.to_trident(mass)))
            worst["bias"] = max(worst["bias"], relative(dyn["bias"], robot.to_trident(bias)))
            worst["gravity"] = max(worst["gravity"], relative(dyn["gravity"], robot.to_trident(gravity)))
    finally:
        os.unlink(on_earth)
        os.unlink(source)
    followers = f", {model.njoints - 1 - robot.n} mimic joints coupled" if robot.coupled else ""
    print(f"{path}: {robot.n} joints{followers}, {len(robot.links)} links, {CONFIGURATIONS} configurations")
    for key, value in worst.items():
        print(f"  {key:<12} max |trident - pinocchio| / (1 + |pinocchio|) = {value:.2e}")
    return max(worst.values())


def without_meshes(path, capsules_as_cylinders=False):
    """A copy of the URDF without its mesh <collision> elements."""
    with open(path) as f:
        text = f.read()
    if capsules_as_cylinders:
        text = text.replace("<capsule ", "<cylinder ")
    text = re.sub(r"<collision>(?:(?!</collision>).)*<mesh[^>]*>(?:(?!</collision>).)*</collision>", "", text, flags=re.S)
    f = tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False)
    f.write(text)
    f.close()
    return f.name


def check_collision(path, srdf, rng):
    stripped = without_meshes(path)
    for_pinocchio = without_meshes(path, capsules_as_cylinders=True)
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(f'[robot]\nurdf = "{stripped}"\n')
        if srdf:
            f.write(f'srdf = "{os.path.abspath(srdf)}"\n')
        problem = f.name
    try:
        robot = Robot(for_pinocchio)
        model, data = robot.model, robot.data
        geom = pin.buildGeomFromUrdf(model, for_pinocchio, pin.GeometryType.COLLISION)
        gdata = pin.GeometryData(geom)
        # trident names a link's only body after the link, else link[k]; pinocchio link_k.
        names = [o.name for o in geom.geometryObjects]
        def pin_name(name):
            m = re.fullmatch(r"(.*)\[(\d+)\]", name)
            return f"{m.group(1)}_{m.group(2)}" if m else f"{name}_0"

        # The pairs: pinocchio's, less the SRDF's, less adjacent joints' (and joint 0, the base).
        geom.addAllCollisionPairs()
        if srdf:
            pin.removeCollisionPairs(model, geom, os.path.abspath(srdf))
        parents = model.parents
        expected_pairs = set()
        for cp in geom.collisionPairs:
            a, b = geom.geometryObjects[cp.first], geom.geometryObjects[cp.second]
            ja, jb = a.parentJoint, b.parentJoint
            if ja == jb or parents[ja] == jb or parents[jb] == ja:
                continue
            expected_pairs.add(frozenset((a.name, b.name)))

        worst = 0.0
        for k in range(CONFIGURATIONS):
            q = robot.random_q(rng)
            out = trident("bodies", problem, "--q", numbers(q))
            pin.updateGeometryPlacements(model, data, geom, gdata, robot.pin_q(q))
            bodies = out["bodies"]
            assert len(bodies) == len(names), f"{len(bodies)} bodies in trident, {len(names)} in pinocchio"
            for body in bodies:
                i = geom.getGeometryId(pin_name(body["name"]))
                assert i < len(names), f"pinocchio has no geometry {pin_name(body['name'])}: {names}"
                g, shape = gdata.oMg[i], geom.geometryObjects[i].geometry
                R, p = g.rotation, g.translation
                kind, s = next(iter(body["shape"].items()))
                if kind == "sphere":
                    want = [*p, shape.radius]
                    got = [*s["center"], s["radius"]]
                elif kind == "box":
                    want = [*g.homogeneous.flatten(), *shape.halfSide]
                    got = [*np.array(s["pose"]).flatten(), *s["half_extents"]]
                else:  # a capsule, or a cylinder as the capsule of its axis
                    h = shape.halfLength
                    want = [*(p - h * R[:, 2]), *(p + h * R[:, 2]), shape.radius]
                    got = [*s["a"], *s["b"], s["radius"]]
                worst = max(worst, relative(got, want))
            if k == 0:
                got_pairs = {frozenset((pin_name(x["a"]), pin_name(x["b"]))) for x in out["pairs"]}
                if got_pairs != expected_pairs:
                    print(f"  pairs differ: trident only {got_pairs - expected_pairs}, pinocchio only {expected_pairs - got_pairs}")
                    worst = max(worst, 1.0)
    finally:
        os.unlink(problem)
        os.unlink(stripped)
        os.unlink(for_pinocchio)
    print(f"{path}: {len(names)} collision objects, {len(expected_pairs)} pairs, {CONFIGURATIONS} configurations")
    print(f"  placements   max |trident - pinocchio| / (1 + |pinocchio|) = {worst:.2e}")
    return worst


def momentum_matrix(model, data, qp):
    """pinocchio's centroidal map (linear momentum, angular momentum about
    the centre of mass) moved to trident's: angular momentum about the
    space origin, H_o = H_c + c × L."""
    ag = pin.computeCentroidalMap(model, data, qp).copy()
    c = data.com[0]
    ag[3:, :] += np.cross(c, ag[:3, :].T).T
    return ag


def base_map(q, qd, arm, nv):
    """T with v = T q̇ (pinocchio's free-flyer velocity from trident's base
    rates and joints), and Ṫ q̇, at trident's q = (x, y, z, yaw, pitch,
    roll, joints); `arm` gives each joint's pinocchio v index."""
    yaw, pitch, roll = q[3:6]
    r = pin.rpy.rpyToMatrix(roll, pitch, yaw)
    rpy, rpy_rate = np.array([roll, pitch, yaw]), qd[[5, 4, 3]]
    t = np.zeros((nv, len(q)))
    t[:3, :3] = r.T
    t[3:6, 3:6] = pin.rpy.computeRpyJacobian(rpy, pin.ReferenceFrame.LOCAL)[:, [2, 1, 0]]
    for k, (_, iv, _) in enumerate(arm):
        t[iv, 6 + k] = 1.0
    v = t @ qd
    t_dot_qd = np.zeros(nv)  # d(Rᵀ)/dt ṗ = −ω × Rᵀ ṗ, and Ė ṙpy
    t_dot_qd[:3] = -np.cross(v[3:6], v[:3])
    t_dot_qd[3:6] = pin.rpy.computeRpyJacobianTimeDerivative(rpy, rpy_rate, pin.ReferenceFrame.LOCAL) @ rpy_rate
    return r, t, t_dot_qd


def pin_configuration(model, q, r, arm):
    """pinocchio's q of trident's floating q (R the base's rotation)."""
    qp = np.zeros(model.nq)
    qp[:3] = q[:3]
    qp[3:7] = pin.Quaternion(r).coeffs()
    put_angles(qp, q[6:], arm)
    return qp


def check_floating(path, rng):
    """The URDF's root link floating (`floating_base`) against pinocchio's
    free-flyer root (`JointModelFreeFlyer`). trident's base coordinates are
    (x, y, z, yaw, pitch, roll) with R = R_z R_y R_x, pinocchio's (position,
    quaternion) with the velocity (Rᵀ ṗ, ω) in the base's frame: v = T q̇
    with T = diag(Rᵀ, E, I), E pinocchio's own rpy Jacobian. So trident's
    Jacobians are J T, its mass matrix Tᵀ M T, its bias Tᵀ h(q, T q̇, Ṫ q̇)
    and its gravity torques Tᵀ g."""
    with tempfile.NamedTemporaryFile("w", suffix=".toml", delete=False) as f:
        f.write(f'[robot]\nurdf = "{os.path.abspath(path)}"\nfloating_base = {{}}\ngravity = {EARTH}\n')
        source = f.name
    try:
        listing = trident("joints", source)
        coupled = bool(listing["followers"])
        model = pin.buildModelFromUrdf(os.path.abspath(path), pin.JointModelFreeFlyer(), mimic=coupled)
        model.gravity.linear = np.array(EARTH)
        data = model.createData()
        joints = listing["joints"]
        n = len(joints)
        assert n == model.nv, f"{n} joints in trident, nv = {model.nv} in pinocchio"
        arm = joint_index(model, joints[6:])
        worst = {"pose": 0.0, "jacobian": 0.0, "mass_matrix": 0.0, "bias": 0.0, "gravity": 0.0, "momentum": 0.0, "com": 0.0}
        for _ in range(CONFIGURATIONS):
            base = np.concatenate([rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.4, 1.4, 3)])
            q = np.concatenate([base, random_q(joints[6:], rng)])
            qd = rng.uniform(-1.0, 1.0, n)
            r, t, a = base_map(q, qd, arm, model.nv)
            qp = pin_configuration(model, q, r, arm)
            v = t @ qd

            links = listing["frames"]
            fk = trident("fk", source, "--q", numbers(q), *[x for link in links for x in ("--frame", link)])["frames"]
            pin.computeJointJacobians(model, data, qp)
            pin.framesForwardKinematics(model, data, qp)
            for link in links:
                fid = model.getFrameId(link, pin.FrameType.BODY)
                worst["pose"] = max(worst["pose"], relative(fk[link]["pose"], data.oMf[fid].homogeneous))
                jac = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.WORLD)
                worst["jacobian"] = max(worst["jacobian"], relative(fk[link]["jacobian"], jac @ t))

            dyn = trident("dyn", source, "--q", numbers(q), "--qd", numbers(qd))
            mass = pin.crba(model, data, qp)
            mass = np.triu(mass) + np.triu(mass, 1).T
            worst["mass_matrix"] = max(worst["mass_matrix"], relative(dyn["mass_matrix"], t.T @ mass @ t))
            worst["bias"] = max(worst["bias"], relative(dyn["bias"], t.T @ pin.rnea(model, data, qp, v, a)))
            gravity = pin.computeGeneralizedGravity(model, data, qp)
            worst["gravity"] = max(worst["gravity"], relative(dyn["gravity"], t.T @ gravity))
            worst["momentum"] = max(worst["momentum"], relative(dyn["momentum_matrix"], momentum_matrix(model, data, qp) @ t))
            worst["com"] = max(worst["com"], relative(dyn["center_of_mass"], pin.centerOfMass(model, data, qp)))
    finally:
        os.unlink(source)
    print(f"{path}, floating: {n} coordinates, {len(links)} links, {CONFIGURATIONS} configurations")
    for key, value in worst.items():
        print(f"  {key:<12} max |trident - pinocchio| / (1 + |pinocchio|) = {value:.2e}")
    return max(worst.values())


def check_free_flight():
    """The bundled free-flying run (`problems/free_flying.toml`: the seed
    robot in orbit, its momentum held at level 1) against pinocchio's
    centroidal map: at every tenth step, the base velocity pinocchio
    predicts from the joints' (zero momentum: A_b v_b = −A_j v_j) is the one
    trident's step gave its base, and the momentum A v is zero."""
    with open(FREE_FLYING, "rb") as f:
        spec = tomllib.load(f)["robot"]
    body = spec["floating_base"]
    i = body.get("inertia", [0.0] * 6)
    tensor = np.array([[i[0], i[3], i[4]], [i[3], i[1], i[5]], [i[4], i[5], i[2]]])
    model = pin.buildModelFromUrdf(os.path.join(os.path.dirname(FREE_FLYING), spec["urdf"]), pin.JointModelFreeFlyer())
    # The body the problem file adds to the root link, in its frame at zero.
    model.inertias[1] = model.inertias[1] + pin.Inertia(body.get("mass", 0.0), np.array(body.get("com", [0.0] * 3)), tensor)
    data = model.createData()
    joints = trident("joints", FREE_FLYING)["joints"]
    arm = joint_index(model, joints[6:])
    n = len(joints)
    out = tempfile.mkdtemp()
    try:
        run = subprocess.run([TRIDENT, "run", FREE_FLYING, "--out", out], capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        with open(os.path.join(out, "trajectory.csv")) as f:
            rows = list(csv.reader(f))[1:]
    finally:
        shutil.rmtree(out)
    worst = {"base_rates": 0.0, "momentum": 0.0}
    for row in rows[::10]:
        q, qd = np.array(row[1 : 1 + n], dtype=float), np.array(row[1 + n : 1 + 2 * n], dtype=float)
        r, t, _ = base_map(q, qd, arm, model.nv)
        ag = pin.computeCentroidalMap(model, data, pin_configuration(model, q, r, arm))
        v = t @ qd
        predicted = np.linalg.solve(ag[:, :6], -ag[:, 6:] @ v[6:])
        worst["base_rates"] = max(worst["base_rates"], relative(v[:6], predicted))
        worst["momentum"] = max(worst["momentum"], float(np.max(np.abs(ag @ v))) / (1.0 + float(np.max(np.abs(ag)))))
    print(f"{FREE_FLYING}: {len(rows)} steps, every tenth against pinocchio's centroidal map")
    for key, value in worst.items():
        print(f"  {key:<12} max |trident - pinocchio| / (1 + |pinocchio|) = {value:.2e}")
    return max(worst.values())


def main():
    paths = sys.argv[1:] or DEFAULT_URDFS
    rng = np.random.default_rng(20240606)
    print(f"pinocchio {pin.__version__}, trident {TRIDENT}")
    worst = max(check(p, rng) for p in paths)
    if not sys.argv[1:]:
        print("mimic joints independent:")
        worst = max(worst, *(check(p, rng, independent=True) for p in INDEPENDENT_URDFS))
        print("floating bases:")
        worst = max(worst, *(check_floating(p, rng) for p in FLOATING_URDFS))
        worst = max(worst, check_free_flight())
        worst = max(worst, *(check_collision(u, s, rng) for u, s in COLLISION_FIXTURES))
    return verdict(worst)


if __name__ == "__main__":
    sys.exit(main())
