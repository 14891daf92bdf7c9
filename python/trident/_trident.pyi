"""Type stubs of trident's native module (python/src/lib.rs)."""

from os import PathLike
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

from . import Status

_Path = Union[str, PathLike[str]]
_Vector = Union[npt.NDArray[np.float64], Sequence[float]]
_Pose = Union[npt.NDArray[np.float64], Sequence[Sequence[float]]]
_Array = npt.NDArray[np.float64]

__version__: str

class TridentError(Exception): ...
class ProblemFileError(TridentError): ...
class UrdfError(TridentError): ...
class InvalidArgument(TridentError): ...
class ResolverError(TridentError): ...
class RunError(TridentError): ...

class IkResult:
    q: List[float]
    status: str
    residual: float
    iterations: int
    @property
    def converged(self) -> bool: ...

class Model:
    @staticmethod
    def from_problem(path: _Path) -> Model: ...
    @staticmethod
    def from_urdf(
        path: _Path,
        joint_order: Optional[Sequence[str]] = None,
        frames: Optional[Sequence[str]] = None,
        gravity: Optional[_Vector] = None,
        mimic: Optional[str] = None,
    ) -> Model: ...
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> Path: ...
    @property
    def nq(self) -> int: ...
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def joint_kinds(self) -> List[str]: ...
    @property
    def frame_names(self) -> List[str]: ...
    @property
    def tips(self) -> List[str]: ...
    @property
    def lower(self) -> _Array: ...
    @property
    def upper(self) -> _Array: ...
    @property
    def velocity(self) -> _Array: ...
    @property
    def acceleration(self) -> _Array: ...
    @property
    def seed(self) -> Optional[_Array]: ...
    @property
    def start_poses(self) -> Dict[str, _Array]: ...
    def fk(self, q: _Vector, frame: Optional[str] = None) -> Any: ...
    def spatial_jacobian(self, q: _Vector, frame: str) -> _Array: ...
    def body_jacobian(self, q: _Vector, frame: str) -> _Array: ...
    def manipulability(self, q: _Vector, frame: str) -> float: ...
    def mass_matrix(self, q: _Vector) -> _Array: ...
    def bias(self, q: _Vector, qd: _Vector) -> _Array: ...
    def gravity(self, q: _Vector) -> _Array: ...
    def solve_pose(
        self,
        targets: Optional[Mapping[str, _Pose]] = None,
        seed: Optional[_Vector] = None,
        max_iterations: Optional[int] = None,
        tolerance: Optional[float] = None,
    ) -> IkResult: ...

class Target:
    def __init__(self, pose: Optional[_Pose] = None, twist: Optional[_Vector] = None) -> None: ...
    @property
    def pose(self) -> Optional[_Array]: ...
    @property
    def twist(self) -> _Array: ...

class StepResult:
    status: Status
    residual: float
    iterations: int
    clarabel: bool
    qd: _Array
    @property
    def level(self) -> Optional[int]: ...
    @property
    def cause(self) -> Optional[str]: ...
    @property
    def reason(self) -> Optional[str]: ...
    @property
    def detail(self) -> str: ...
    @property
    def report(self) -> Optional[Dict[str, Any]]: ...

class Resolver:
    @staticmethod
    def from_problem(model: Model, frames: Optional[Sequence[str]] = None) -> Resolver: ...
    @property
    def kind(self) -> str: ...
    @property
    def frames(self) -> List[str]: ...
    @property
    def locked(self) -> List[str]: ...
    @property
    def levels(self) -> List[List[str]]: ...
    def step(
        self, q: _Vector, qd_prev: _Vector, targets: Mapping[str, Union[_Pose, Target]], dt: float
    ) -> Tuple[_Array, StepResult]: ...
    def lock(self, joint: str) -> None: ...
    def unlock(self, joint: str) -> None: ...
    def release(self, joint: str, damping: float = 0.0) -> None: ...
    def bounds(self) -> Tuple[_Array, _Array]: ...

class UnifiedResolver(Resolver):
    def __init__(
        self,
        model: Model,
        frames: Sequence[str],
        *,
        gain: Optional[float] = None,
        rcond: Optional[float] = None,
        damping: Optional[float] = None,
        null_space: Optional[str] = None,
        null_space_gain: float = 1.0,
    ) -> None: ...

class WristResolver(Resolver):
    def __init__(
        self,
        model: Model,
        frames: Sequence[str],
        *,
        gain: Optional[float] = None,
        rcond: Optional[float] = None,
        damping: Optional[float] = None,
        null_space: Optional[str] = None,
        null_space_gain: float = 1.0,
    ) -> None: ...

class QpResolver(Resolver):
    def __init__(
        self,
        model: Model,
        levels: Optional[Sequence[Any]] = None,
        *,
        frames: Optional[Sequence[str]] = None,
        gain: Optional[float] = None,
        mode: Optional[str] = None,
        solver: Optional[str] = None,
        locked: Optional[Sequence[str]] = None,
        released: Union[None, Sequence[str], Mapping[str, float]] = None,
        obstacles: Optional[Sequence[Any]] = None,
        limit_zone: Optional[float] = None,
        rcond: Optional[float] = None,
        task_tolerance: Optional[float] = None,
        warm_start: Optional[bool] = None,
        level_tolerance: Optional[float] = None,
        regularization: Optional[float] = None,
        max_iterations: Optional[int] = None,
        tolerance: Optional[float] = None,
        iterative_refinement: Optional[bool] = None,
    ) -> None: ...
    def report(self) -> Dict[str, Any]: ...

def run(problem: _Path, out: Optional[_Path] = None, jobs: Optional[int] = None) -> Dict[str, Any]: ...
def compare(problem: _Path, out: Optional[_Path] = None) -> Dict[str, Any]: ...
