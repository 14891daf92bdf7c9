#!/usr/bin/env python3
"""An independent oracle for trident's MJCF import: MuJoCo itself.

For each MJCF, at random configurations within the limits, compares
trident's `fk --json` (the pose and spatial Jacobian of every body and
site), `dyn --json` (mass matrix, bias C(q, q̇) q̇ + g(q), gravity torques
under the file's <option gravity>) and `bodies --json` (each collision
geom placed at q) with MuJoCo's `xpos`/`xmat`, `site_xpos`/`site_xmat`,
`mj_jacBody`/`mj_jacSite`, `mj_fullM`, `qfrc_bias` and `geom_xpos`/
`geom_xmat`, and the pairs of collision geoms trident watches with those
MuJoCo's collision detection takes (on the model piled up at the origin,
where it reports a contact for each pair its filters let through). Joints are
matched by name (trident's q order is MuJoCo's
qpos order; the check does not rely on it). MuJoCo's Jacobians are of the
point, world-aligned; trident's are spatial (the velocity of the point at
the world origin): v_s = v_p − ω × p.

The fixtures: the hand-written ones in tests/mjcf/ (default classes, an
include, degrees, every orientation, inertias from geoms), the bundled
problems/arm7.xml, and the MJCFs MuJoCo writes (`mj_saveLastXML`) when it
compiles the seed robot's URDF and the two-arm fixture's, written to a
temporary folder. arm.xml gives its joints armature (by default class and
by joint), which both add to the mass matrix's diagonal. tests/mjcf/floating.xml
floats on a free joint, checked through the map between trident's base
coordinates and MuJoCo's qvel (`check_free`).

`.ci/run` runs it after pinocchio's. By hand, from the repository root:

    python3 -m venv /tmp/mj-venv && /tmp/mj-venv/bin/pip install mujoco numpy
    cargo build --release
    /tmp/mj-venv/bin/python tests/oracle/mujoco_check.py

TRIDENT names the binary (default target/release/trident); MJCF paths given
as arguments replace the fixtures. Exits 1 when a difference exceeds 1e-9
(relative to 1 + the magnitude), or when the fixtures' files disagree on
which joints, bodies, sites and collision geoms there are.
"""

import os
import sys
import tempfile

import mujoco
import numpy as np

from common import CONFIGURATIONS, TRIDENT, numbers, relative, trident, verdict

HAND_WRITTEN = ["tests/mjcf/arm.xml", "tests/mjcf/radian.xml", "tests/mjcf/wall.xml", "problems/arm7.xml"]
# MJCFs whose first body floats on a free joint.
FREE = ["tests/mjcf/floating.xml"]
# URDFs MuJoCo compiles and saves as MJCF (no meshes: MuJoCo would load them).
FROM_URDF = ["problems/trinal16.urdf", "tests/urdf/two_arms.urdf"]
# Pairs of collision geoms nearer than this at the zero configuration are not
# compared: trident's safety distance by default, 0.03 m, plus 0.1 m for a
# cylinder taken as a capsule (see check_pairs).
NEAR_ZERO = 0.13
# The geom types trident watches.
PRIMITIVES = {int(t) for t in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE,
                               mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_BOX)}


def pose(p, r):
    g = np.eye(4)
    g[:3, :3], g[:3, 3] = np.asarray(r).reshape(3, 3), p
    return g


def spatial(jacp, jacr, p):
    """MuJoCo's Jacobian of the point p (world-aligned) as trident's spatial one."""
    return np.vstack([jacp - np.cross(jacr.T, p).T, jacr])


def frames_worst(worst, fk, model, data, bodies, sites, columns):
    """Every body's and site's pose and spatial Jacobian (MuJoCo's taken to
    trident's columns by `columns`) against trident's `fk`, into `worst`."""
    jacp, jacr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    for names, at, rotation, jacobian in [
        (bodies, data.xpos, data.xmat, mujoco.mj_jacBody),
        (sites, data.site_xpos, data.site_xmat, mujoco.mj_jacSite),
    ]:
        for i, name in enumerate(names):
            p = at[i]
            jacobian(model, data, jacp, jacr, i)
            worst["pose"] = max(worst["pose"], relative(fk[name]["pose"], pose(p, rotation[i])))
            worst["jacobian"] = max(worst["jacobian"], relative(fk[name]["jacobian"], columns(spatial(jacp, jacr, p))))


def check(path, rng):
    model = mujoco.MjModel.from_xml_path(path)
    data = mujoco.MjData(model)
    listing = trident("joints", path)
    joints = listing["joints"]
    n = len(joints)
    assert n == model.nv == model.nq, f"{n} joints in trident, nq = {model.nq}, nv = {model.nv} in MuJoCo"
    qadr = [model.joint(j["name"]).qposadr[0] for j in joints]
    vadr = [model.joint(j["name"]).dofadr[0] for j in joints]
    bodies = [model.body(i).name or f"body{i}" for i in range(model.nbody)]
    sites = [model.site(i).name or f"site{i}" for i in range(model.nsite)]
    frames = set(listing["frames"])
    missing = [f for f in bodies + sites if f not in frames]
    assert not missing, f"trident has no frame for {missing}"

    # MuJoCo's collision geoms, named as trident names them: after their body, body[k] for several.
    per_body = {}
    for g in range(model.ngeom):
        watched = model.geom_contype[g] or model.geom_conaffinity[g]
        if watched and int(model.geom_type[g]) in PRIMITIVES:
            per_body.setdefault(model.geom_bodyid[g], []).append(g)
    geoms = {}
    for b, gs in per_body.items():
        for k, g in enumerate(gs):
            geoms[bodies[b] if len(gs) == 1 else f"{bodies[b]}[{k}]"] = g

    pairs = check_pairs(path, model, geoms)
    worst = {"pose": 0.0, "jacobian": 0.0, "mass_matrix": 0.0, "bias": 0.0, "gravity": 0.0, "geoms": 0.0}
    frame_args = [a for f in bodies + sites for a in ("--frame", f)]
    for _ in range(CONFIGURATIONS):
        q = np.array([rng.uniform(max(j["lower"] or -np.pi, -np.pi), min(j["upper"] or np.pi, np.pi)) for j in joints])
        qd = rng.uniform(-1.0, 1.0, n)
        data.qpos[:] = 0.0
        data.qvel[:] = 0.0
        data.qpos[qadr] = q
        mujoco.mj_forward(model, data)
        gravity = data.qfrc_bias.copy()
        data.qvel[vadr] = qd
        mujoco.mj_forward(model, data)
        bias = data.qfrc_bias.copy()

        fk = trident("fk", path, "--q", numbers(q), *frame_args)["frames"]
        frames_worst(worst, fk, model, data, bodies, sites, lambda j: j[:, vadr])

        dyn = trident("dyn", path, "--q", numbers(q), "--qd", numbers(qd))
        mass = np.zeros((model.nv, model.nv))
        # MuJoCo 4 takes the data (`d.M`); MuJoCo 3 the sparse matrix `d.qM`.
        try:
            mujoco.mj_fullM(model, data, mass)
        except TypeError:
            mujoco.mj_fullM(model, mass, data.qM)
        worst["mass_matrix"] = max(worst["mass_matrix"], relative(dyn["mass_matrix"], mass[np.ix_(vadr, vadr)]))
        worst["bias"] = max(worst["bias"], relative(dyn["bias"], bias[vadr]))
        worst["gravity"] = max(worst["gravity"], relative(dyn["gravity"], gravity[vadr]))

        placed = trident("bodies", path, "--q", numbers(q))["bodies"]
        names = {b["name"] for b in placed}
        assert names == set(geoms), f"collision bodies: trident only {names - set(geoms)}, MuJoCo only {set(geoms) - names}"
        for body in placed:
            g = geoms[body["name"]]
            p, r = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3)
            size = model.geom_size[g]
            kind, s = next(iter(body["shape"].items()))
            if kind == "sphere":
                want, got = [*p, size[0]], [*s["center"], s["radius"]]
            elif kind == "box":
                want, got = [*pose(p, r).flatten(), *size], [*np.array(s["pose"]).flatten(), *s["half_extents"]]
            else:  # a capsule, or a cylinder as the capsule of its axis segment
                want = [*(p - size[1] * r[:, 2]), *(p + size[1] * r[:, 2]), size[0]]
                got = [*s["a"], *s["b"], s["radius"]]
            worst["geoms"] = max(worst["geoms"], relative(got, want))
    print(f"{path}: {n} joints, {len(bodies)} bodies, {len(sites)} sites, {len(geoms)} collision geoms, "
          f"{pairs} pairs watched as MuJoCo collides them, {CONFIGURATIONS} configurations")
    for key, value in worst.items():
        print(f"  {key:<12} max |trident - MuJoCo| / (1 + |MuJoCo|) = {value:.2e}")
    return max(worst.values())


def check_pairs(path, model, geoms):
    """The pairs trident watches are those MuJoCo collides: contype and
    conaffinity, the parent filter, welded bodies and <exclude>, as MuJoCo
    applies them. The model edited (MjSpec) so that every body sits at the
    origin and every geom is a sphere of 1 m there: then mj_collision makes
    a contact for every pair of geoms its filters let through and for no
    other; compared with trident's watched pairs of the same geoms. Except
    near each other: trident leaves out, by design, pairs closer than its
    safety distance at the zero configuration (parts that touch there, as a
    base against the first link), and takes a cylinder as the capsule of
    its axis, up to its radius longer; so only the pairs at least
    NEAR_ZERO apart at zero (by mj_geomDistance, on the model as written)
    are compared. Returns how many were."""
    spec = mujoco.MjSpec.from_file(path)
    for placed in [*spec.bodies, *spec.frames]:
        placed.pos = [0.0, 0.0, 0.0]
    for g in spec.geoms:
        if int(g.type) in PRIMITIVES:
            g.type, g.size, g.pos, g.fromto = mujoco.mjtGeom.mjGEOM_SPHERE, [1.0, 0.0, 0.0], [0.0] * 3, [np.nan] * 6
    piled = spec.compile()
    assert piled.ngeom == model.ngeom, f"{path}: the edited model has {piled.ngeom} geoms, not {model.ngeom}"
    data = mujoco.MjData(piled)
    mujoco.mj_forward(piled, data)
    at_zero = mujoco.MjData(model)
    mujoco.mj_forward(model, at_zero)
    ours = set(geoms.values())
    apart = {frozenset((g, h)) for g in ours for h in ours
             if g < h and mujoco.mj_geomDistance(model, at_zero, g, h, NEAR_ZERO, None) >= NEAR_ZERO}
    collided = {frozenset((int(c.geom1), int(c.geom2))) for c in data.contact[:data.ncon]} & apart
    watched = {frozenset((geoms[p["a"]], geoms[p["b"]])) for p in trident("bodies", path)["pairs"]} & apart
    name = lambda g: model.geom(g).name or f"geom {g}"  # noqa: E731
    show = lambda ps: sorted(tuple(sorted(map(name, p))) for p in ps)  # noqa: E731
    assert watched == collided, (f"{path}: pairs trident alone watches {show(watched - collided)}, "
                                 f"MuJoCo alone collides {show(collided - watched)}")
    return len(watched)


def hat(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rot(axis, angle):
    """The rotation by `angle` about the unit `axis` (Rodrigues)."""
    k = hat(axis)
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k


def check_free(path, rng):
    """An MJCF whose first body floats on a free joint. trident's base
    coordinates are (x, y, z, yaw, pitch, roll): the body at p₀ + (x, y, z),
    turned R = R_z R_y R_x from its written orientation R₀ about world
    axes; MuJoCo's qpos has the position and the quaternion of R R₀, its
    qvel the world velocity of the body's origin and the angular velocity in
    the body's frame. So qvel = T q̇ with T = diag(I, (R R₀)ᵀ E, I), E the
    world angular velocity per angle rate, and trident's Jacobians are
    J T, its mass matrix Tᵀ M T, its bias Tᵀ (h(q, T q̇) + M Ṫ q̇) and its
    gravity torques Tᵀ g."""
    model = mujoco.MjModel.from_xml_path(path)
    data = mujoco.MjData(model)
    joints = trident("joints", path)["joints"]
    n = len(joints)
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    assert len(free) == 1 and n == model.nv, f"{n} coordinates in trident, nv = {model.nv} in MuJoCo"
    body = model.jnt_bodyid[free[0]]
    q0 = model.body_pos[body].copy()
    r0 = np.zeros(9)
    mujoco.mju_quat2Mat(r0, model.body_quat[body])
    r0 = r0.reshape(3, 3)
    qadr, vadr = model.jnt_qposadr[free[0]], model.jnt_dofadr[free[0]]
    arm = [(model.joint(j["name"]).qposadr[0], model.joint(j["name"]).dofadr[0]) for j in joints[6:]]
    bodies = [model.body(i).name or f"body{i}" for i in range(model.nbody)]
    sites = [model.site(i).name or f"site{i}" for i in range(model.nsite)]
    frame_args = [a for f in bodies + sites for a in ("--frame", f)]
    ex, ey, ez = np.eye(3)
    worst = {"pose": 0.0, "jacobian": 0.0, "mass_matrix": 0.0, "bias": 0.0, "gravity": 0.0}
    for _ in range(CONFIGURATIONS):
        base = np.concatenate([rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.4, 1.4, 3)])
        rest = [rng.uniform(max(j["lower"] or -np.pi, -np.pi), min(j["upper"] or np.pi, np.pi)) for j in joints[6:]]
        q = np.concatenate([base, rest])
        qd = rng.uniform(-1.0, 1.0, n)
        yaw, pitch, roll = q[3:6]
        rz, ry, rx = rot(ez, yaw), rot(ey, pitch), rot(ex, roll)
        r = rz @ ry @ rx
        yaw_rate, pitch_rate, roll_rate = qd[3:6]
        # World angular velocity per rate: yaw about z, pitch about the turned y, roll about the turned x.
        e = np.column_stack([ez, rz @ ey, rz @ ry @ ex])
        t = np.zeros((model.nv, n))
        t[vadr : vadr + 3, :3] = np.eye(3)
        t[vadr + 3 : vadr + 6, 3:6] = (r @ r0).T @ e
        for k, (_, v) in enumerate(arm):
            t[v, 6 + k] = 1.0
        # Ṫ q̇: only the angular block moves; d(Rᵀ)/dt ω_w = −Rᵀ ω_w × ω_w = 0 leaves (R R₀)ᵀ Ė ṙpy.
        turning = ez * yaw_rate + rz @ ey * pitch_rate
        e_dot = pitch_rate * yaw_rate * np.cross(ez, rz @ ey) + roll_rate * np.cross(turning, rz @ ry @ ex)
        a = np.zeros(model.nv)
        a[vadr + 3 : vadr + 6] = (r @ r0).T @ e_dot

        data.qpos[:] = 0.0
        data.qvel[:] = 0.0
        data.qpos[qadr : qadr + 3] = q0 + q[:3]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, (r @ r0).flatten())
        data.qpos[qadr + 3 : qadr + 7] = quat
        for theta, (qa, _) in zip(q[6:], arm):
            data.qpos[qa] = theta
        mujoco.mj_forward(model, data)
        gravity = data.qfrc_bias.copy()
        data.qvel[:] = t @ qd
        mujoco.mj_forward(model, data)
        mass = np.zeros((model.nv, model.nv))
        try:
            mujoco.mj_fullM(model, data, mass)
        except TypeError:
            mujoco.mj_fullM(model, mass, data.qM)
        bias = data.qfrc_bias + mass @ a

        fk = trident("fk", path, "--q", numbers(q), *frame_args)["frames"]
        frames_worst(worst, fk, model, data, bodies, sites, lambda j: j @ t)
        dyn = trident("dyn", path, "--q", numbers(q), "--qd", numbers(qd))
        worst["mass_matrix"] = max(worst["mass_matrix"], relative(dyn["mass_matrix"], t.T @ mass @ t))
        worst["bias"] = max(worst["bias"], relative(dyn["bias"], t.T @ bias))
        worst["gravity"] = max(worst["gravity"], relative(dyn["gravity"], t.T @ gravity))
    print(f"{path}: a free joint and {n - 6} joints, {len(bodies)} bodies, {len(sites)} sites, {CONFIGURATIONS} configurations")
    for key, value in worst.items():
        print(f"  {key:<12} max |trident - MuJoCo| / (1 + |MuJoCo|) = {value:.2e}")
    return max(worst.values())


def main():
    rng = np.random.default_rng(20261218)
    print(f"MuJoCo {mujoco.__version__}, trident {TRIDENT}")
    paths = sys.argv[1:]
    with tempfile.TemporaryDirectory() as tmp:
        if not paths:
            paths = list(HAND_WRITTEN)
            for urdf in FROM_URDF:
                saved = os.path.join(tmp, os.path.basename(urdf).replace(".urdf", ".xml"))
                mujoco.mj_saveLastXML(saved, mujoco.MjModel.from_xml_path(urdf))
                paths.append(saved)
        worst = max(check(p, rng) for p in paths)
        if not sys.argv[1:]:
            worst = max(worst, *(check_free(p, rng) for p in FREE))
    return verdict(worst)


if __name__ == "__main__":
    sys.exit(main())
