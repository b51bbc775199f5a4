"""The paper's virtual-point method extended to lead modules of 2m links (m >= 3 modules).

The paper solves one module (Eqs. 1-3) and two (Eqs. 4-15) and states in its conclusion
that an n-link module needs n - 1 virtual points.  For ``2m`` links those are the ``m - 1``
module-end points ``M_j`` (where module j meets module j + 1; VP_M for m = 2) and the ``m``
connecting points ``C_i`` (VP_C1, VP_C2 for m = 2): ``(m - 1) + m = 2m - 1``.  Each step is
the printed one, applied module by module:

* the ``M_j`` are the vertices of ``m`` equal chords ``L_V`` from BP to TP on one circle
  (the isosceles triangle of Eqs. 4-7 with m sides), placed by Eqs. 8-9
  (:func:`~snakeik.ik.virtual_points.construction.module_end_vps`);
* module i starts at its base ``B_i`` (BP, then the previous module's end recomputed by
  forward kinematics, Eq. 14); its connecting point is ``C_i`` = Eq. 11/12 (``L1`` along
  the horizontal direction from ``B_i`` to ``M_i``, or to TP for the last module, at
  ``B_i``'s height); theta_{2i-1} and theta_{2i} follow from Eq. 13 (signed 3-D angles);
* Eq. 15 corrects theta_1 at the end.

For m = 2 this is exactly :func:`snakeik.ik.virtual_points.solver._solve_four_link`
(``tests/test_paper_long.py`` checks it to 1e-12 rad).  Derivation and reach:
``docs/long_modules.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.virtual_points import construction as vp
from snakeik.ik.virtual_points.chain import ModuleSolution, dh_link, eq15_gamma, signed_angle
from snakeik.model.angles import wrap_angle
from snakeik.model.robot import Robot

__all__ = ["solve_modules"]


def solve_modules(
    robot: Robot, tp: NDArray[np.float64], *, lv: float, base_angle: str = "eq4", correction: bool = True
) -> ModuleSolution:
    """Virtual-point IK of a lead module of ``2m >= 4`` links (identical modules), targets ``tp (N, 3)`` mm.

    Parameters
    ----------
    robot : Robot
        ``2m`` links of identical modules (:func:`~snakeik.ik.virtual_points.solver.unsupported_reason`).
    tp : ndarray, shape (N, 3)
        Targets, mm, base frame.
    lv : float
        L_V, the chord of each module, mm (default of the method: ``L1 + L2``).
    base_angle : {"eq4", "eq17"}
        ``"eq17"`` mirrors every module-end point to the other side of BP-TP (Eq. 17).
    correction : bool
        Apply Eq. 15 to theta_1.

    Returns
    -------
    ModuleSolution
        ``q (N, 2m)``; extras ``vp_connecting (N, m, 3)``, ``vp_module (N, m - 1, 3)`` (module
        ends recomputed by FK, Eq. 14), ``vp_module_geometric (N, m - 1, 3)``, ``base_angle``
        (N,) (the first chord's angle to BP-TP, Eq. 4 for m = 2), ``gamma`` (N,),
        ``q_uncorrected (N, 2m)``.
    """
    a = [float(x) for x in robot.a]
    tw = [float(x) for x in robot.alpha]
    n = robot.n
    m = n // 2
    N = tp.shape[0]
    lc = vp.norm(tp)
    beta = vp.equal_chord_angle(lc, lv, m)
    sign = -1.0 if base_angle == "eq17" else 1.0
    ends = vp.module_end_vps(tp, beta, lv, m, sign)  # (N, m - 1, 3)
    sigma = vp.connecting_sigma(np.full(N, lv), a[0], a[1])  # Eq. 10 (0 for L_V = L1 + L2)
    R = np.broadcast_to(np.eye(3), (N, 3, 3))
    o = np.zeros((N, 3))
    q = np.empty((N, n))
    conn = np.empty((N, m, 3))
    mods = np.empty((N, m - 1, 3))
    for i in range(m):
        toward = ends[:, i] if i < m - 1 else tp
        c = vp.connecting_vp(o, toward, sigma, a[2 * i])  # Eqs. 11-12 at the base's height
        conn[:, i] = c
        if i == 0:
            ep = np.broadcast_to(np.array([a[0], 0.0, 0.0]), (N, 3))  # EP: default tip of link 1
            th = signed_angle(ep, c, R[:, :, 2])  # Eq. 13, k = 1
        else:
            th = signed_angle(R[:, :, 0], c - o, R[:, :, 2])  # Eq. 13, k = 2i - 1
        R, o = dh_link(R, o, th, a[2 * i], tw[2 * i])
        q[:, 2 * i] = th
        th = signed_angle(R[:, :, 0], toward - o, R[:, :, 2])  # Eq. 13, k = 2i
        R, o = dh_link(R, o, th, a[2 * i + 1], tw[2 * i + 1])  # Eq. 14: the module end by FK
        q[:, 2 * i + 1] = th
        if i < m - 1:
            mods[:, i] = o
    gamma = eq15_gamma(robot, q, tp, lc) if correction else np.zeros(N)
    qc = q.copy()
    qc[:, 0] = wrap_angle(q[:, 0] + gamma)
    alpha1 = sign * (m - 1) * beta / 2.0
    extras = {
        "vp_connecting": conn,
        "vp_module": mods,
        "vp_module_geometric": ends,
        "base_angle": alpha1,
        "gamma": gamma,
        "q_uncorrected": q,
    }
    return ModuleSolution(qc, extras)
