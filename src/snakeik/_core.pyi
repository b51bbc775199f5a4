"""
The compiled core of snakeik (C++17): kinematics and the exact IK solvers.
"""

from collections.abc import Sequence
import enum
from typing import Annotated

import numpy
from numpy.typing import NDArray


NEAREST_RADIUS: float = 0.125

class Status(enum.Enum):
    REACHED = 0

    UNREACHABLE = 1

    COLLISION = 5

    OUTSIDE_LIMITS = 6

class Chain:
    """A DH chain: columns a, alpha, d, theta_offset, lower, upper; base 4x4."""

    def __init__(self) -> None: ...

    @property
    def a(self) -> list[float]: ...

    @a.setter
    def a(self, arg: Sequence[float], /) -> None: ...

    @property
    def alpha(self) -> list[float]: ...

    @alpha.setter
    def alpha(self, arg: Sequence[float], /) -> None: ...

    @property
    def d(self) -> list[float]: ...

    @d.setter
    def d(self, arg: Sequence[float], /) -> None: ...

    @property
    def theta_offset(self) -> list[float]: ...

    @theta_offset.setter
    def theta_offset(self, arg: Sequence[float], /) -> None: ...

    @property
    def lower(self) -> list[float]: ...

    @lower.setter
    def lower(self, arg: Sequence[float], /) -> None: ...

    @property
    def upper(self) -> list[float]: ...

    @upper.setter
    def upper(self, arg: Sequence[float], /) -> None: ...

    @property
    def base(self) -> list[float]: ...

    @base.setter
    def base(self, arg: Sequence[float], /) -> None: ...

    @property
    def n(self) -> int: ...

def fk_tip(chain: Chain, q: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], threads: int = 1) -> NDArray[numpy.float64]:
    """Tips (N, 3) mm of configurations q (N, n) rad."""

def fk_points(chain: Chain, q: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], threads: int = 1) -> NDArray[numpy.float64]:
    """Base, joint origins and tip (N, n + 1, 3) mm."""

def fk_frames(chain: Chain, q: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], threads: int = 1) -> NDArray[numpy.float64]:
    """Frames (N, n + 1, 4, 4), mm."""

def jacobian(chain: Chain, q: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], threads: int = 1) -> NDArray[numpy.float64]:
    """Position Jacobians (N, 3, n) mm/rad."""

class ShortModel:
    """Constants of a 2- or 4-link lead module (ExactModel)."""

    @property
    def n(self) -> int: ...

    @property
    def full_turn(self) -> bool: ...

    @property
    def binding(self) -> bool: ...

    @property
    def wide(self) -> bool: ...

    @property
    def L(self) -> float: ...

    @property
    def umin(self) -> float: ...

    @property
    def umax(self) -> float: ...

    @property
    def scale(self) -> float: ...

    @property
    def tol_floor_mm(self) -> float: ...

    @property
    def lipschitz_mm(self) -> float: ...

def short_model(chain: Chain) -> ShortModel:
    """
    The exact solver's constants of a 2- or 4-link chain (ValueError if unsupported).
    """

def solve_short_closest(model: ShortModel, targets: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], reference: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], tol_mm: float, tracking: bool, threads: int = 1) -> tuple:
    """
    Criterion 'closest' for targets (N, 3) mm: (q (N, n), tip (N, 3), error_mm (N,), status (N,) int8).
    """

def solve_short_one(model: ShortModel, target: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], reference: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], tol_mm: float, tracking: bool) -> tuple:
    """
    Criterion 'closest' for one target (3,) mm, the function a batch row calls: (values (n + 4,) = q, tip, error_mm; status int).  Keeps the GIL (one target: releasing it would cost more than the solve).
    """

class Criterion(enum.Enum):
    CLOSEST = 0

    LIMITS = 1

    CLEARANCE = 2

DEFAULT_SAMPLES: int = 64

class ShortLimits:
    """
    The chain and the nearest-point grid of a 2- or 4-link module's limits.
    """

    @property
    def grid_count(self) -> int: ...

def short_limits(chain: Chain, model: ShortModel) -> ShortLimits:
    """
    What the search needs of the chain `model` was made from (its grid for binding limits).
    """

def solve_short_search(model: ShortModel, limits: ShortLimits, targets: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], reference: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], criterion: Criterion, samples: int, tol_mm: float, tracking: bool, centers: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], radii: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], link_radius: float, threads: int = 1, meshes: Sequence[Mesh] = [], mesh_tolerance_mm: float = 0.0, fields: Sequence[MeshField] = [], mesh_pose: Sequence[float] = [], bounded: bool = False) -> tuple:
    """
    Criteria 'closest', 'limits' and 'clearance' (spheres: centers (m, 3), radii (m,) mm; meshes, their clearance by their fields when given, else the path of mesh_tolerance_mm; link_radius mm) with samples and any joint ranges for targets (N, 3) mm: (q (N, n), tip (N, 3), error_mm (N,), status (N,) int8); bounded: the teleoperation tick's bounded work with binding limits (SearchOptions::bounded).
    """

class AimModel:
    """A 4-link lead module with its insertion stage (aim.hpp)."""

    @property
    def ins_lo(self) -> float: ...

    @property
    def ins_hi(self) -> float: ...

def aim_model(chain: Chain, ins_lo: float, ins_hi: float) -> AimModel:
    """The aiming model of a 4-link chain and its insertion limits (mm)."""

DEFAULT_AIM_SAMPLES: int = 4

def aim_short_all(model: AimModel, target: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], direction: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], s_lo: float, s_hi: float, samples: int) -> tuple:
    """
    Every exact pose for target (3,) mm and direction (3,) (base frame) with the stage in [s_lo, s_hi]: (poses (k, 5) = q1..q4 rad, s mm; the count found).
    """

def aim_short(model: AimModel, targets: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], directions: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], reference: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], criterion: Criterion, samples: int, tol_mm: float, tol_rad: float, centers: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], radii: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], link_radius: float, nearest: bool = True, threads: int = 1, meshes: Sequence[Mesh] = [], fields: Sequence[MeshField] = [], mesh_pose: Sequence[float] = []) -> tuple:
    """
    Position + tool axis for targets (N, 3) mm and unit directions (N, 3) (base frame), reference (1 or N, 5): spheres centers (m, 3), radii (m,) mm (base frame), link_radius mm; nearest: descend to the nearest pose where none reaches the target (else the reference): (q (N, 4), s (N,), tip (N, 3), axis (N, 3), error_mm (N,), error_rad (N,), clearance_mm (N,), solutions (N,) int, status (N,) int8).
    """

class AimLongModel:
    """A lead module of 2n >= 6 links for aiming (aim_long.hpp)."""

    @property
    def n(self) -> int: ...

    @property
    def stage(self) -> bool: ...

AIM_LONG_MAX_LINKS: int = 16

def aim_long_model(chain: Chain, stage: bool, ins_lo: float, ins_hi: float, s0: float) -> AimLongModel:
    """
    The aiming model of a longer chain: the stage solved (within ins_lo..ins_hi, mm) or fixed at s0.
    """

def aim_long(model: AimLongModel, targets: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], directions: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], reference: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], criterion: Criterion, tol_mm: float, tol_rad: float, centers: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], radii: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], link_radius: float, nearest: bool = True, threads: int = 1, meshes: Sequence[Mesh] = [], fields: Sequence[MeshField] = [], mesh_pose: Sequence[float] = []) -> tuple:
    """
    Position + tool axis for a longer chain: targets (N, 3) mm, directions (N, 3), reference (1 or N, n + 1) = joints rad and stage mm: (q (N, n), s, tip, axis, error_mm, error_rad, clearance_mm, solutions, status).
    """

class Teleop:
    """
    One teleoperation loop: exact IK closest to the reference, then the velocity/acceleration clamp and the obstacle guard (teleop.hpp).
    """

    def __init__(self, kind: int, short_model: ShortModel | None, short_limits: ShortLimits | None, long_model: LongModel | None, rate_hz: float, vmax: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], amax: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], lower: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], upper: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], reference_goal: bool, tol_mm: float, long_steps: int, base_identity: bool, base_pose: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], centers: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], radii: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], required_mm: float, reach: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], a: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], d: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], ca: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], sa: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], off: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], base_rot: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], base_pt: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], q0: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], fields: Sequence[MeshField] = [], link_radius: float = 0.0) -> None: ...

    def step(self, target: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)]) -> NDArray[numpy.float64]:
        """One tick toward target (3,) mm, world frame: the new command (n,) rad."""

    def reset(self, q0: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)]) -> None: ...

    def clearance_mm(self, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)]) -> float: ...

    @property
    def q(self) -> list[float]: ...

    @property
    def v(self) -> list[float]: ...

    @property
    def goal(self) -> list[float]: ...

    @property
    def status(self) -> int: ...

    @property
    def reachable(self) -> bool: ...

    @property
    def error_mm(self) -> float: ...

    @property
    def ticks(self) -> int: ...

def capsule_sphere_clearance(points: Annotated[NDArray[numpy.float64], dict(shape=(None, None, None), order='C', device='cpu', writable=False)], centers: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], radii: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], link_radius: float = 0.0, threads: int = 1) -> NDArray[numpy.float64]:
    """
    Signed clearance (N, k - 1, m) mm of every link capsule of chains (N, k, 3) to every sphere.
    """

def point_polyline_distance(points: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], curve: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)]) -> NDArray[numpy.float64]:
    """Distance (N,) mm of points (N, 3) to the polyline curve (M, 3)."""

class ConfigSpace:
    """
    Clearance of configurations and certified edges among spheres and meshes (cspace.hpp).
    """

    def __init__(self, chain: Chain, centers: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], radii: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], fields: Sequence[MeshField], link_radius: float, lo: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], hi: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], reach: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], required_mm: float, sweep_tol_mm: float) -> None: ...

    def clearance(self, q: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], threads: int = 1) -> NDArray[numpy.float64]:
        """Smallest capsule clearance (B,) mm of configurations q (B, n) rad."""

    def edges_valid(self, a: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], b: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], initial: int = 32, threads: int = 1) -> NDArray[numpy.uint8]:
        """Whether each edge a (E, n) -> b (E, n) is certified valid (E,) uint8."""

def topp_ra(grid: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], dq: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], ddq: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], vmax: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], amax: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], x_start: float = 0.0, x_end: float = 0.0) -> tuple:
    """
    TOPP-RA under joint velocity and acceleration limits (topp.hpp): (sd (N + 1,) path velocities, status: 0 ok, 1 uncontrollable, 2 bad input).
    """

class FollowLead:
    """Follow-the-lead module steps of one snake along one path (follow.hpp)."""

    def __init__(self, kind: int, snake: Chain, links_per_module: int, lead_modules: int, module_length: float, gap: int, gap_a1: float, gap_a2: float, gap_radius: float, path: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], cum: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], tol_mm: float, long_steps: int, criterion: Criterion, samples: int, short_model: ShortModel | None, short_limits: ShortLimits | None, long_model: LongModel | None) -> None: ...

    def lead_frame(self, s: float, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)]) -> NDArray[numpy.float64]:
        """
        The lead's base frame (4, 4) at stage position s mm and angles q (n,) rad.
        """

    def crossing(self, T: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], u: float) -> tuple:
        """
        (found, point (3,) mm, arc mm): where the path leaves the lead's reach after arc u.
        """

    def solve_at(self, s: float, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], u: float, reference: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)] | None = None) -> tuple:
        """
        (found, q, point, arc, error_mm, status): the via-point from arc u at state (s, q), the lead solved.
        """

    def step(self, s: float, q: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], u: float) -> tuple:
        """
        (found, s, q, point, arc, error_mm, status): one module step from (s, q), last via-point at arc u.
        """

    @property
    def n(self) -> int: ...

    @property
    def lead_base(self) -> int: ...

    @property
    def kind(self) -> int: ...

class LongModel:
    """Constants of a 2n-link lead module, 2n >= 6 (LongModel)."""

    @property
    def n(self) -> int: ...

    @property
    def full_turn(self) -> bool: ...

    @property
    def typed(self) -> bool: ...

    @property
    def scale(self) -> float: ...

    @property
    def tol_floor_mm(self) -> float: ...

def long_model(chain: Chain) -> LongModel:
    """
    The 2n-link exact solver's constants of a chain (ValueError if unsupported).
    """

class LongCriterion(enum.Enum):
    CLOSEST = 0

    LIMITS = 1

    CLEARANCE = 2

    BENDING = 3

MAX_LONG_SAMPLES: int = 4096

def solve_long(model: LongModel, targets: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], reference: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], criterion: LongCriterion, steps: int, samples: int, tol_mm: float, centers: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], radii: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], link_radius: float, threads: int = 1, meshes: Sequence[Mesh] = [], mesh_tolerance_mm: float = 0.0, fields: Sequence[MeshField] = [], mesh_pose: Sequence[float] = [], bounded: bool = False) -> tuple:
    """
    The 2n-link solver for targets (N, 3) mm, any criterion (clearance: spheres centers (m, 3), radii (m,) mm and meshes, link_radius mm), steps, tail samples and joint ranges: (q (N, n), tip (N, 3), error_mm (N,), status (N,) int8, workspace_gap_mm (N,), polished (N,) uint8); bounded: a tracking loop's bounded work with binding limits (LongOptions::bounded).
    """

def solve_long_one(model: LongModel, target: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], reference: Annotated[NDArray[numpy.float64], dict(shape=(None,), order='C', device='cpu', writable=False)], tol_mm: float, steps: int = 3, bounded: bool = False) -> tuple:
    """
    Criterion 'closest' for one target (3,) mm, the function a batch row calls: (values (n + 5,) = q, tip, error_mm, workspace_gap_mm; status int; polished bool); bounded: the teleoperation tick's bounded work with binding limits (LongOptions::bounded).  Keeps the GIL.
    """

class MeshInterior(enum.Enum):
    SURFACE = 0

    SOLID = 1

    FREE = 2

MESH_DEPTH_TOL_MM: float = 1e-06

class Mesh:
    """A triangle mesh with its box tree and pseudonormals (mesh.hpp)."""

    def __init__(self, vertices: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], faces: Annotated[NDArray[numpy.int64], dict(shape=(None, None), order='C', device='cpu', writable=False)], interior: MeshInterior) -> None:
        """vertices (V, 3) mm, faces (F, 3) int64; builds the tree."""

    @property
    def vertex_count(self) -> int: ...

    @property
    def face_count(self) -> int: ...

    @property
    def interior(self) -> MeshInterior: ...

    @property
    def volume(self) -> float:
        """Enclosed volume, mm^3."""

    def signed_distance(self, points: Annotated[NDArray[numpy.float64], dict(shape=(None, None), order='C', device='cpu', writable=False)], threads: int = 1) -> NDArray[numpy.float64]:
        """Signed distances (N,) mm of points (N, 3) mm (> 0 free, < 0 obstacle)."""

    def polyline_clearance(self, chains: Annotated[NDArray[numpy.float64], dict(shape=(None, None, None), order='C', device='cpu', writable=False)], radius: float, tolerance_mm: float = 0.0, threads: int = 1, relative: float = 0.0) -> NDArray[numpy.float64]:
        """
        Signed clearance (N, k - 1) mm of the capsules between consecutive points of chains (N, k, 3) mm (tolerance_mm > 0 or relative > 0: the conservative path, at most tolerance_mm + relative * distance below the exact value).
        """

class MeshField:
    """A conservative signed-distance field of a Mesh (mesh_field.hpp)."""

    def __init__(self, mesh: Mesh, spacing_mm: float, margin_mm: float, band_mm: float) -> None:
        """Builds the grid (exact values within band_mm of the surface)."""

    @property
    def spacing_mm(self) -> float: ...

    @property
    def band_mm(self) -> float: ...

    @property
    def node_count(self) -> int: ...

    @property
    def exact_nodes(self) -> int: ...

    @property
    def error_mm(self) -> float:
        """Worst under-report near the surface, mm."""

    def polyline_lower_bound(self, chains: Annotated[NDArray[numpy.float64], dict(shape=(None, None, None), order='C', device='cpu', writable=False)], radius: float, threads: int = 1) -> NDArray[numpy.float64]:
        """
        Lower bounds (N, k - 1) mm of the capsule clearances of chains (N, k, 3) mm.
        """
