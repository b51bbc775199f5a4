"""How closely two computations of one answer must agree (issue #26 item 2).

Several tests compare two code paths that compute the same answer: a batch against a loop over
its rows, one target (a batch of one) against its row of a batch, a chunked computation against
one call.  Where both run numpy they are not always the same arithmetic: numpy picks its SIMD
kernels for ``sin``, ``cos``, ``arctan2``, ``arccos``, ``exp`` and for reductions at run time, by
CPU (AVX-512 with SVML, AVX2, or plain C) and by array length, stride and alignment, and these
kernels differ from each other (and from the C library's ``math``, which itself has CPU-specific
FMA variants of some functions) by a few ulp (an ulp of an angle near pi is 4.4e-16 rad).  Two
paths that agree bit for bit on one machine can then differ in the last bit on another: such
checks compare at the tolerances below, which follow from the arithmetic.  Bit for bit stays only
where the same code runs on the same inputs (a deterministic rerun, a value passed through, a
copy, one compiled function applied to each target alone).

How far a last-bit difference moves an answer depends on the answer's conditioning, which the
tests measure rather than guess: the target moved by one ulp either way
(:func:`one_ulp_up`, :func:`one_ulp_down`) shows how much the answer responds to its last bits.
An answer may also be discontinuous in the target (a one-ulp move jumps to another member of
the self-motion): there two arithmetics may give two different valid answers, and only what
holds for every valid answer is checked.

See "Tests that pass on any CPU" in ``docs/reliability.md``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

import snakeik
from snakeik.ik.redundancy import joint_distance
from snakeik.model.angles import wrap_angle

#: q from two computations at a well-conditioned point, rad.  Each joint angle comes out of a
#: short closed-form chain (a few atan2 / acos / sqrt of values of ~100 mm) with a few ulp of
#: error in each: ~1e-15 rad.  1e-9 rad (~2e6 ulp of pi) leaves room for moderately
#: ill-conditioned points and is still far below anything a robot or a test can see.  Where
#: the one-ulp response is measured, the tolerance grows with it (:data:`ULPS`).
Q_RAD = 1e-9

#: A tip, a distance or an error from two computations, mm: |values| <= ~300 mm (ulp 5.7e-14 mm),
#: a few dozen rounded operations; 1e-9 mm is ~2e4 ulp.
TIP_MM = 1e-9

#: The tip of one configuration by two forward chains (a solver's and :func:`snakeik.fk`), in
#: ulp of the reach: a few dozen rounded products and sums of values <= the reach.
FK_ULPS = 64

#: How many ulps of its target a last-bit difference between two arithmetics is worth.  Each
#: libm or SIMD function is within ~4 ulp; a chain of a few dozen of them moves the answer as
#: a target moved by at most some tens of ulp would.  The answer moves linearly in that (at a
#: regular point) or like its square root (at a fold of the self-motion, theta4 = 0 or pi,
#: where q ~ sqrt(last bits of an interval end point)), so ``ULPS`` x the measured one-ulp
#: response bounds the difference in both cases.
ULPS = 100

#: q and its joint distance to the reference from two computations at a fold of the self-motion
#: (theta4 = 0 or pi of a 4-link tail, a double root of eq. 4), rad.  There the answer sits at an
#: end point of the feasible theta1 set, computed as the arccos of a cosine whose last bits
#: differ between two arithmetics: q moves like sqrt(2 x 2^-52) = 2.1e-8 rad per last bit of
#: that cosine (acos(1 - 2^-52) = 1.49e-8 rad: one answer has theta4 = 0, the other 1.49e-8),
#: times the few joints and ulps of the chain.  A move of the target by one ulp does not show
#: this (the end point's cosine need not change), so the probes below cannot measure it.
FOLD_RAD = 1e-7

#: Two configurations that are not the same (beyond the tolerance above) are a tie of the
#: criterion "closest" when both are valid answers and their joint distances to the reference
#: agree to this, rad: e.g. the mirror images ``(q1, q2, q3, q4)`` and ``(-q1, q2, -q3, q4)`` of
#: a target on the plane y = 0 with reference 0.  Which member wins depends on the last bit,
#: and either is right.  1e-8 rad is 10 x ``Q_RAD``: a distance summed over <= 10 joints each
#: known to ``Q_RAD`` cannot tell two members apart more finely.
TIE_COST_RAD = 1e-8

#: q of an iterative method from a batch and from a loop over its rows where the answer is well
#: posed (see ``PROBE_RAD``), rad: 1e-6 rad, the fuzz suite's batch == loop bound, ~100x below
#: the resolution of an iterative method's 1e-3 mm stopping tolerance (|d tip / d q| ~ 100 mm/rad).
ITERATIVE_Q_RAD = 1e-6

#: An iterative answer can be chaotic: dozens of nonlinear steps amplify a last-bit difference,
#: and a target moved by one ulp moves q by up to 3 rad (the Jacobian transpose at unit gain,
#: which diverges; DLS and SVD-DLS on some huge targets; measured by the tests that use it).  A
#: row is compared only when moving its target by one ulp moves q by at most ``PROBE_RAD``: its
#: response to a last-bit difference is then ~10x below ``ITERATIVE_Q_RAD``.  Elsewhere only the
#: invariants (finite, honest error, success within tolerance and limits) are checked.
PROBE_RAD = 1e-7


def one_ulp_up(target: ArrayLike) -> NDArray[np.float64]:
    """The target with every coordinate moved up by one ulp, mm: a probe of how much an answer
    depends on the last bit of its input (see ``PROBE_RAD``).

    Parameters
    ----------
    target : array_like, shape (..., 3)
        mm.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    return np.asarray(np.nextafter(np.asarray(target, float), np.inf))


def one_ulp_down(target: ArrayLike) -> NDArray[np.float64]:
    """The target with every coordinate moved down by one ulp, mm (see :func:`one_ulp_up`).

    Parameters
    ----------
    target : array_like, shape (..., 3)
        mm.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    return np.asarray(np.nextafter(np.asarray(target, float), -np.inf))


def angle_gap(q_a: ArrayLike, q_b: ArrayLike) -> NDArray[np.float64]:
    """Largest wrapped joint difference of each row, rad.

    Parameters
    ----------
    q_a, q_b : array_like, shape (..., n)
        Joint angles, rad.

    Returns
    -------
    ndarray, shape (...)
        ``max_j |wrap(q_a - q_b)|``, rad.
    """
    d = np.abs(wrap_angle(np.asarray(q_a, float) - np.asarray(q_b, float)))
    return np.asarray(d.max(axis=-1, initial=0.0))


def at_fold(q_a: NDArray[np.float64], q_b: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Rows where either answer's last joint (theta4 of the last four links) is within FOLD_RAD of 0 or
    pi, or where the two answers' sin(theta_last) have opposite signs or a zero (the fold between)."""
    s_a, s_b = np.sin(q_a[..., -1]), np.sin(q_b[..., -1])
    return np.asarray((np.abs(s_a) <= FOLD_RAD) | (np.abs(s_b) <= FOLD_RAD) | (s_a * s_b <= 0.0))


def assert_same_configuration(
    robot: snakeik.Robot,
    q_a: ArrayLike,
    q_b: ArrayLike,
    targets: ArrayLike,
    *,
    reference: ArrayLike,
    tol_mm: float,
    probes: tuple[ArrayLike, ...] = (),
    iterate_rad: float = 0.0,
) -> int:
    """Two exact-solver answers for the same targets (e.g. one target and its batch row) are the
    same solution to rounding, or a tie of the criterion.

    Both must reach their target within ``tol_mm`` and lie inside the limits.  Then, per row:
    q agrees within ``max(Q_RAD, ULPS * s)`` and the joint distance to the reference within
    ``max(Q_RAD, ULPS * c)``, where ``s`` and ``c`` are the largest changes of q and of that
    distance between ``q_a`` and the ``probes`` (answers for the targets moved by one ulp:
    the row's measured response to its last bits); or the row is a tie: the distances agree
    within ``TIE_COST_RAD``.

    Parameters
    ----------
    robot : snakeik.Robot
    q_a, q_b : array_like, shape (..., n)
        The two answers, rad.
    targets : array_like, shape (..., 3)
        mm.
    reference : array_like, shape (n,) or (..., n)
        The reference the answers were chosen for, rad (reduced to within a turn of the limits
        when it is huge, so that the wrapped distance is exact).
    tol_mm : float
        The solver's tolerance, mm.
    probes : tuple of array_like, each shape (..., n)
        The answers (from either path) for the targets moved by one ulp up and down, rad;
        none: every row is taken as well conditioned.
    iterate_rad : float
        For answers that are iterates of a fixed number of descent steps, each kept only where it
        lowers the distance to the reference (the 2n-link solver's projected Gauss-Newton steps):
        where a late step changes that distance by no more than its last bits, one arithmetic keeps
        it and the other does not, and the answers differ by about that step.  Rows whose q and
        distance agree within ``iterate_rad`` are the same answer.  0: not iterates.

    Returns
    -------
    int
        How many rows are ties (different members, equally near).
    """
    qa = np.asarray(q_a, float)
    qb = np.asarray(q_b, float)
    t = np.asarray(targets, float)
    lo, hi = robot.limits[:, 0], robot.limits[:, 1]
    # snakeik.fk is another implementation of the tip: FK_ULPS of the reach on top of tol_mm
    slack = FK_ULPS * np.finfo(float).eps * robot.reach
    for name, q in (("a", qa), ("b", qb)):
        miss = np.linalg.norm(np.asarray(snakeik.fk(robot, q)) - t, axis=-1)
        assert np.all(miss <= tol_mm + slack), f"answer {name} misses its target by {miss.max()} mm"
        assert np.all((q >= lo - 1e-12) & (q <= hi + 1e-12)), f"answer {name} leaves the limits"
    cost_a = joint_distance(qa, reference)
    s = np.zeros(qa.shape[:-1])
    c = np.zeros(qa.shape[:-1])
    for p in probes:
        s = np.maximum(s, angle_gap(qa, p))
        c = np.maximum(c, np.abs(cost_a - joint_distance(p, reference)))
    gap = angle_gap(qa, qb)
    cost = np.abs(cost_a - joint_distance(qb, reference))
    same = (gap <= np.maximum(Q_RAD, ULPS * s)) & (cost <= np.maximum(Q_RAD, ULPS * c))
    same |= at_fold(qa, qb) & (gap <= FOLD_RAD) & (cost <= FOLD_RAD)
    same |= (gap <= iterate_rad) & (cost <= iterate_rad)
    tie = ~same & (cost <= TIE_COST_RAD)
    bad = ~same & ~tie
    assert not bad.any(), (
        f"{int(bad.sum())} rows differ: q by up to {gap[bad].max()} rad, the distance to the "
        f"reference by up to {cost[bad].max()} rad (one-ulp response {s[bad].max()} rad)"
    )
    return int(tie.sum())
