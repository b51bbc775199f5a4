"""The built-in IK methods, declared as data (:class:`~snakeik.ik.spec.MethodSpec`).

Reading this module imports no solver: every function is a ``"module:function"``
path that :mod:`snakeik.ik.registry` imports on first use.  The defaults shown
here are the solvers' own (``tests/test_registry.py`` checks each against the
function's signature).
"""

from __future__ import annotations

from snakeik.ik.iterative.profile import PAPER_DAMPING_MM, PAPER_GAIN, PAPER_MAX_ITERATIONS
from snakeik.ik.spec import MethodSpec, OptionSpec
from snakeik.model.tolerances import (
    EXACT_TOL_MM,
    ITERATIVE_STALL_TOL_MM,
    ITERATIVE_TOL_MM,
    LINK_RADIUS_MM,
    PAPER_TOL_MM,
)

__all__ = ["BUILTIN"]

_EXACT = MethodSpec(
    name="exact",
    function="snakeik.ik.exact.solver:solve_exact",
    single="snakeik.ik.exact.solver:solve_exact_single",
    supports="snakeik.ik.exact.model:supports_reason",
    summary="exact, complete closed-form IK; redundancy resolved by a criterion",
    robots=(
        "the paper's lead modules: 2 or 4 links (an even number >= 6 with snakeik.ik.exact.long), d = 0, "
        "twists +-pi/2 within 1e-4 rad (typed twists: closed form, then Newton steps; a_2 != a_3 for 4 links)"
    ),
    tol_mm=EXACT_TOL_MM,
    point_extras=("nearest_point",),
    options=(
        OptionSpec(
            "criterion",
            "{'closest', 'limits', 'clearance', 'bending'}",
            "closest",
            "redundancy resolution: nearest the reference, mid-range of the limits, most clearance, "
            "or least total bending ('bending': lead modules of 6 or more links only)",
        ),
        OptionSpec(
            "reference",
            "array (n,) or (..., n) rad",
            None,
            "configuration(s) the 'closest' criterion stays near (default zeros); one per target allowed",
            per_target=True,
        ),
        OptionSpec(
            "samples",
            "int | None",
            None,
            "theta1 samples of the self-motion over one full turn (default 0 for 'closest', else 64)",
        ),
        OptionSpec(
            "obstacles",
            "Spheres",
            None,
            "spheres to keep clear of, mm, world frame (needed by 'clearance')",
            frame="obstacles",
        ),
        OptionSpec("link_radius", "float", LINK_RADIUS_MM, "capsule radius of every link for clearances, mm"),
        OptionSpec("tol_mm", "float", EXACT_TOL_MM, "tip error at or below which a target is reached, mm"),
        OptionSpec(
            "steps",
            "int | None",
            None,
            "projected Gauss-Newton steps along the self-motion that improve the criterion "
            "(lead modules of 6 or more links only; default 3 for 'closest', 6 for 'bending')",
        ),
        OptionSpec(
            "threads",
            "int",
            1,
            "threads the compiled core splits a batch over (1: the calling thread, 0: one per hardware "
            "thread); each target is solved alone, so the answers do not depend on it",
        ),
        OptionSpec(
            "bounded",
            "bool",
            False,
            "a tracking loop's bounded work with joint ranges narrower than a full turn (what Teleop asks "
            "for): no sampled search, projected Levenberg-Marquardt steps from the reference for the rest",
        ),
    ),
)

_PAPER = MethodSpec(
    name="paper",
    aliases=("virtual-points",),
    function="snakeik.ik.virtual_points.solver:solve_paper",
    supports="snakeik.ik.virtual_points.solver:unsupported_reason",
    summary="the paper's non-iterative virtual-point method (Omisore et al. 2017, Eqs. 1-17)",
    robots=(
        "the paper's lead modules of 2m links (2, 4 as printed; 6, 8, ... by the n - 1 virtual points "
        "of its conclusion): identical modules, twists alternating +-pi/2, d = 0, no joint offsets"
    ),
    tol_mm=PAPER_TOL_MM,
    point_extras=(
        "vp_1",
        "vp_c1",
        "vp_m",
        "vp_c2",
        "vp_m_geometric",
        "vp_connecting",
        "vp_module",
        "vp_module_geometric",
    ),
    options=(
        OptionSpec("lv", "float | None", None, "L_V1 = L_V2 of triangle BP-VP_M-TP, mm (default L1 + L2)"),
        OptionSpec("vp_m", "{'eq8-9', 'eq5-7'}", "eq8-9", "construction of the mid virtual point VP_M"),
        OptionSpec("base_angle", "{'eq4', 'eq17'}", "eq4", "Eq. 4's base angle or its negation (Eq. 17)"),
        OptionSpec(
            "bisector_height", "float | None", None, "height of VP_M above the chord, mm (overrides Eq. 7)"
        ),
        OptionSpec("correction", "bool", True, "apply the Eq. 15 correction of theta_1 where it helps"),
        OptionSpec("tol_mm", "float", PAPER_TOL_MM, "tip error at or below which a target is reached, mm"),
    ),
)


def _iterative_options(*first: OptionSpec) -> tuple[OptionSpec, ...]:
    """``first`` followed by the options every iterative baseline shares (driver.check_options)."""
    return (
        *first,
        OptionSpec(
            "max_iterations", "int", PAPER_MAX_ITERATIONS, "iterations allowed per target (paper: 500)"
        ),
        OptionSpec("tol_mm", "float", ITERATIVE_TOL_MM, "convergence tolerance on the tip error, mm"),
        OptionSpec(
            "q0",
            "float or array (n,) or (..., n) rad",
            None,
            "start configuration(s) (default zeros, as in the paper); one per target allowed",
            per_target=True,
        ),
        OptionSpec(
            "stall_iterations",
            "int | None",
            None,
            "stop as STALLED after this many iterations without improvement (default off)",
        ),
        OptionSpec(
            "stall_tol_mm", "float", ITERATIVE_STALL_TOL_MM, "improvement that resets the stall counter, mm"
        ),
        OptionSpec(
            "clamp_limits",
            "bool",
            False,
            "clip iterates to robot.limits (default: wrap into [-pi, pi); q outside them is OUTSIDE_LIMITS)",
        ),
    )


_GAIN = OptionSpec("gain", "float", PAPER_GAIN, "step gain alpha (paper: 1)")
_DAMPING = OptionSpec("damping", "float", PAPER_DAMPING_MM, "damping lambda, mm (paper: 1)")

_JT = MethodSpec(
    name="jacobian-transpose",
    function="snakeik.ik.iterative.jacobian:solve_jacobian_transpose",
    summary="Jacobian-transpose iteration q += alpha J^T e (Buss Sec. 4)",
    tol_mm=ITERATIVE_TOL_MM,
    options=_iterative_options(
        OptionSpec(
            "gain",
            "float or 'buss'",
            PAPER_GAIN,
            "step gain alpha, rad/mm^2 (paper: 1), or Buss's optimal step",
        )
    ),
)
_DLS = MethodSpec(
    name="dls",
    function="snakeik.ik.iterative.jacobian:solve_dls",
    summary="damped least squares, dq = J^T (J J^T + lambda^2 I)^-1 e (Buss Sec. 6)",
    tol_mm=ITERATIVE_TOL_MM,
    options=_iterative_options(_GAIN, _DAMPING),
)
_SVD_DLS = MethodSpec(
    name="svd-dls",
    function="snakeik.ik.iterative.jacobian:solve_svd_dls",
    summary="damped least squares through the SVD (Buss Sec. 7); damping 0 is the pseudoinverse",
    tol_mm=ITERATIVE_TOL_MM,
    options=_iterative_options(_GAIN, _DAMPING),
)
_CCD = MethodSpec(
    name="ccd",
    function="snakeik.ik.iterative.ccd:solve_ccd",
    summary="cyclic coordinate descent, tip joint first (Wang & Chen 1991)",
    tol_mm=ITERATIVE_TOL_MM,
    options=_iterative_options(),
)
_FABRIK = MethodSpec(
    name="fabrik",
    function="snakeik.ik.iterative.fabrik:solve_fabrik",
    summary="FABRIK with hinge-constrained reaching passes (Aristidou & Lasenby 2011)",
    tol_mm=ITERATIVE_TOL_MM,
    options=(
        *_iterative_options(),
        OptionSpec("match_axes", "bool", True, "backward pass also matches the forward pass's hinge axes"),
    ),
)

#: The built-in methods, in listing order.
BUILTIN: tuple[MethodSpec, ...] = (_EXACT, _PAPER, _JT, _DLS, _SVD_DLS, _CCD, _FABRIK)
