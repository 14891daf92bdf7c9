"""trident: redundancy resolution for tree-structured (multi-branch) manipulators.

Python bindings of the Rust library trident-ik: product-of-exponentials
kinematics and dynamics, position IK, the paper's pseudo-inverse resolvers
(unified Eq. 7, wrist-partitioned Eqs. 8-15) and trident's strict-hierarchy
QP resolver.

    import numpy as np, trident
    model = trident.Model.from_problem("problems/trinal16.toml")
    start = model.solve_pose()                       # IK to the file's start poses
    qp = trident.QpResolver(model, [["E2", "E3"], [trident.Objective("torque")]])
    goal = model.fk(start.q, "E2"); goal[2, 3] += 0.001
    qd, result = qp.step(start.q, np.zeros(model.nq), {"E2": goal, "E3": model.fk(start.q, "E3")}, 0.01)
    assert result.status is trident.Status.SOLVED

Arrays are float64 numpy arrays, in and out; q is in the model's joint
order (`model.joint_names`). Every error is a TridentError subclass with
the library's one-line message.
"""

from __future__ import annotations

import enum
from typing import Any, Dict, List, Optional, Sequence, Union

# The enum first: the native module looks it up when a resolver is built.


class Status(enum.Enum):
    """How a step ended. SOLVED: the tasks that must be met are (for the QP,
    level 1; the levels below optimised as far as it leaves room).
    DEGRADED: a level is not met (StepResult.level and .cause say which and
    why; the best answer within the limits is returned). FAILED: no answer
    (StepResult.reason says why), qd is zero."""

    SOLVED = "solved"
    DEGRADED = "degraded"
    FAILED = "failed"


from ._trident import (  # noqa: E402
    IkResult,
    InvalidArgument,
    Model,
    ProblemFileError,
    QpResolver,
    Resolver,
    ResolverError,
    RunError,
    StepResult,
    Target,
    TridentError,
    UnifiedResolver,
    UrdfError,
    WristResolver,
    __version__,
    compare,
    run,
)

Vec3 = Sequence[float]


def _drop_none(d: Dict[str, Any]) -> Dict[str, Any]:
    return {k: v for k, v in d.items() if v is not None}


class FrameTask:
    """Track a frame's target: its full pose, or selected world axes of its
    origin's velocity (`position`, 3 booleans) and of its angular velocity
    (`orientation`); `gain` the pose feedback K (1/s; default the
    resolver's). The problem file's { frame = "E2", ... }."""

    def __init__(
        self,
        frame: str,
        position: Optional[Sequence[bool]] = None,
        orientation: Optional[Sequence[bool]] = None,
        gain: Optional[float] = None,
    ) -> None:
        self.frame, self.position, self.orientation, self.gain = frame, position, orientation, gain

    def entry(self) -> Dict[str, Any]:
        pos = None if self.position is None else [bool(x) for x in self.position]
        rot = None if self.orientation is None else [bool(x) for x in self.orientation]
        return _drop_none({"frame": self.frame, "position": pos, "orientation": rot, "gain": self.gain})

    def __repr__(self) -> str:
        return f"FrameTask({self.entry()})"


class RelativeTask:
    """Track `frame`'s pose in the frame `to` (a two-handed grasp of a
    carried object); the target from both frames' targets, else the relative
    pose of the first step. The problem file's { relative = "E3", to = "E2" }."""

    def __init__(self, frame: str, to: str, gain: Optional[float] = None) -> None:
        self.frame, self.to, self.gain = frame, to, gain

    def entry(self) -> Dict[str, Any]:
        return _drop_none({"relative": self.frame, "to": self.to, "gain": self.gain})

    def __repr__(self) -> str:
        return f"RelativeTask({self.entry()})"


class Objective:
    """A per-joint objective ranked like a task: "torque", "kinetic_energy",
    "manipulability", "clearance", "joint_centering", "min_velocity",
    "min_acceleration" (and "posture": see PostureTask). `gain` for the
    gradient objectives (default 1); `form` "directional" (default: the
    levels below keep only the rate along the gradient) or "full"."""

    def __init__(self, name: str, gain: Optional[float] = None, form: Optional[str] = None) -> None:
        self.name, self.gain, self.form = name, gain, form

    def entry(self) -> Dict[str, Any]:
        return _drop_none({"objective": self.name, "gain": self.gain, "form": self.form})

    def __repr__(self) -> str:
        return f"Objective({self.entry()})"


class PostureTask(Objective):
    """θ̇ ≈ K (q_ref − θ): towards `q` (one value per joint, in joint order),
    or without `q` towards the configuration of the first step."""

    def __init__(
        self, q: Optional[Sequence[float]] = None, gain: Optional[float] = None, form: Optional[str] = None
    ) -> None:
        super().__init__("posture", gain, form)
        self.q = None if q is None else [float(x) for x in q]

    def entry(self) -> Dict[str, Any]:
        return _drop_none({**super().entry(), "q": self.q})


Task = Union[str, FrameTask, RelativeTask, Objective, Dict[str, Any]]


class Level:
    """One priority level: its tasks, met together in least squares, its
    `weight` in weighted mode (default 1), and whether a step must meet it to
    be solved (`required`; level 1 always must, a level below only if
    asked)."""

    def __init__(
        self, tasks: Union[Task, Sequence[Task]], weight: Optional[float] = None, required: Optional[bool] = None
    ) -> None:
        self.tasks = list(tasks) if isinstance(tasks, (list, tuple)) else [tasks]
        self.weight = weight
        self.required = required

    def entry(self) -> Dict[str, Any]:
        return _drop_none({"tasks": self.tasks, "weight": self.weight, "required": self.required})

    def __repr__(self) -> str:
        return f"Level({self.tasks!r}, weight={self.weight!r}, required={self.required!r})"


class Sphere:
    """An obstacle (or, with `joint`, a body on that joint's link at the
    zero configuration): the points within `radius` of `center` (m)."""

    def __init__(self, name: str, center: Vec3, radius: float, joint: Optional[str] = None) -> None:
        self.name, self.center, self.radius, self.joint = name, list(center), radius, joint

    def entry(self) -> Dict[str, Any]:
        return _drop_none(
            {"name": self.name, "joint": self.joint, "sphere": {"center": self.center, "radius": self.radius}}
        )


class Capsule:
    """The points within `radius` of the segment a-b (m); with `joint`, a
    link's capsule at the zero configuration."""

    def __init__(self, name: str, a: Vec3, b: Vec3, radius: float, joint: Optional[str] = None) -> None:
        self.name, self.a, self.b, self.radius, self.joint = name, list(a), list(b), radius, joint

    def entry(self) -> Dict[str, Any]:
        return _drop_none(
            {"name": self.name, "joint": self.joint, "capsule": {"a": self.a, "b": self.b, "radius": self.radius}}
        )


class Box:
    """The box of `half_extents` about `center`, its axes the columns of
    `rotation` (default identity)."""

    def __init__(
        self,
        name: str,
        center: Vec3,
        half_extents: Vec3,
        rotation: Optional[Sequence[Sequence[float]]] = None,
        joint: Optional[str] = None,
    ) -> None:
        self.name, self.center, self.half_extents, self.joint = name, list(center), list(half_extents), joint
        self.rotation = None if rotation is None else [list(r) for r in rotation]

    def entry(self) -> Dict[str, Any]:
        shape = _drop_none({"center": self.center, "half_extents": self.half_extents, "rotation": self.rotation})
        return _drop_none({"name": self.name, "joint": self.joint, "box": shape})


__all__: List[str] = [
    "Box",
    "Capsule",
    "FrameTask",
    "IkResult",
    "InvalidArgument",
    "Level",
    "Model",
    "Objective",
    "PostureTask",
    "ProblemFileError",
    "QpResolver",
    "RelativeTask",
    "Resolver",
    "ResolverError",
    "RunError",
    "Sphere",
    "Status",
    "StepResult",
    "Target",
    "TridentError",
    "UnifiedResolver",
    "UrdfError",
    "WristResolver",
    "compare",
    "run",
]
