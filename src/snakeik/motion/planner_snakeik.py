"""snakeik's own collision-free joint-space planner: batched, lazy, self-motion aware.

Every step tests many configurations or edges in one numpy pass
(:class:`~snakeik.motion.cspace.ConfigChecker`; edges are *certified* by the Lipschitz
bound of the capsule clearance, not merely sampled):

1. the straight edge start -> goal;
2. two-edge detours start -> v -> goal through a batch of candidate via-configurations
   ``v``: points of the straight line pushed sideways (Gaussian, widening each round),
   uniform samples, and *self-motion* samples -- exact-IK configurations whose tip lies on
   the straight tip line between start and goal, at random theta1 of the solution family
   (:mod:`snakeik.ik.exact.batch`), so the chain swings around an organ while the tip goes
   straight (from the second round on).  Candidates are certified cheapest first, a group of
   :data:`_GROUP` per pass; the first certified detour wins;
3. a lazy PRM (Bohlin & Kavraki 2000) over all valid samples so far plus new uniform
   batches: shortest path on a k-nearest-neighbour graph, only the edges of that path
   certified (all at once); failing edges are removed and the search repeats, until a
   path is certified or the time budget ends.

The result is a polyline of configurations (shortcutting is :func:`snakeik.motion.plan.shortcut`).
"""

from __future__ import annotations

import heapq
import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from snakeik.motion.cspace import ConfigChecker

__all__ = ["SearchResult", "plan_snakeik"]

Array = NDArray[np.float64]

#: Candidate via-configurations per detour round.
_BATCH = 96
#: Detour rounds before the roadmap.
_ROUNDS = 3
#: Cheapest detour candidates certified per round, and per numpy pass.
_DETOUR_TRIES = 24
_GROUP = 8
#: Neighbours per roadmap node.
_K = 10


@dataclass(frozen=True, eq=False)
class SearchResult:
    """A planner's raw answer: ``path (k, n)`` (empty when not found), ``stage`` (which step
    found it: ``"direct"``, ``"detour"``, ``"roadmap"``, ``""``), checks made."""

    path: Array
    stage: str
    configurations_checked: int


def _tip_line_samples(
    checker: ConfigChecker, start: Array, goal: Array, rng: np.random.Generator, count: int
) -> Array:
    """Configurations with the tip on the straight tip line start -> goal (random theta1)."""
    from snakeik.ik.exact import batch as xb
    from snakeik.ik.exact.model import exact_model, unsupported_reason

    robot = checker.robot
    if unsupported_reason(robot) is not None or robot.n != 4:
        return np.empty((0, checker.n))
    m = exact_model(robot)
    pts = checker.joints(np.stack([start, goal]))[:, -1]
    base = np.asarray(robot.base, dtype=float)
    bp = checker.joints(np.zeros((1, checker.n)))[0, 0]
    u = rng.uniform(0.15, 0.85, count)
    world = pts[0] + u[:, None] * (pts[1] - pts[0])
    local = (world - bp) @ base[:3, :3]  # into the chain's base frame
    t1 = rng.uniform(-math.pi, math.pi, count)
    x, y, z = local[:, 0], local[:, 1], local[:, 2]
    try:
        theta = xb.branches4(m, t1, x, y, z)
    except Exception:  # pragma: no cover - the template signature is internal
        return np.empty((0, checker.n))
    q_all, viol = _branch_output(theta)
    if q_all.size == 0:
        return np.empty((0, checker.n))
    q = q_all - np.asarray(m.offset)
    q = (q + math.pi) % (2 * math.pi) - math.pi
    ok = np.isfinite(q).all(axis=-1) & (viol <= 1e-6)
    out: Array = q[ok]
    return out


def _branch_output(theta: object) -> tuple[Array, Array]:
    """(q (k, 4), violation (k,)) from :func:`snakeik.ik.exact.batch.branches4`'s output."""
    if isinstance(theta, tuple) and len(theta) == 2:
        q, viol = np.asarray(theta[0], dtype=float), np.asarray(theta[1], dtype=float)
        if q.ndim >= 2 and q.shape[-1] == 4:
            return q.reshape(-1, 4), viol.reshape(-1)
    return np.empty((0, 4)), np.empty(0)


def _detour(
    checker: ConfigChecker, start: Array, goal: Array, rng: np.random.Generator, sigma: float, tip_line: bool
) -> tuple[Array | None, int]:
    n = checker.n
    k = _BATCH // 3
    u = rng.uniform(0.2, 0.8, (k, 1))
    side = start + u * (goal - start) + rng.normal(0.0, sigma, (k, n))
    parts = [side, checker.sample_uniform(rng, k)]
    if tip_line:
        parts.append(_tip_line_samples(checker, start, goal, rng, k // 2))
    cand = np.vstack(parts)
    lo = np.where(np.isfinite(checker.lo), checker.lo, -math.pi)
    hi = np.where(np.isfinite(checker.hi), checker.hi, math.pi)
    cand = np.minimum(np.maximum(cand, lo), hi)
    good = cand[checker.valid(cand)]
    checked = len(cand)
    if len(good) == 0:
        return None, checked
    cost = np.linalg.norm(good - start, axis=1) + np.linalg.norm(goal - good, axis=1)
    good = good[np.argsort(cost)[:_DETOUR_TRIES]]
    # cheapest first, a group per pass: the first certified detour ends the search
    for g in range(0, len(good), _GROUP):
        grp = good[g : g + _GROUP]
        e = len(grp)
        ok = checker.edges_valid(
            np.vstack([np.tile(start, (e, 1)), grp]), np.vstack([grp, np.tile(goal, (e, 1))]), initial=8
        )
        both = ok[:e] & ok[e:]
        if both.any():
            return np.stack([start, grp[int(np.argmax(both))], goal]), checked
    return None, checked


def _dijkstra(nbr: list[dict[int, float]], src: int, dst: int) -> list[int] | None:
    dist = {src: 0.0}
    prev: dict[int, int] = {}
    heap = [(0.0, src)]
    done = set()
    while heap:
        d, i = heapq.heappop(heap)
        if i in done:
            continue
        if i == dst:
            path = [dst]
            while path[-1] != src:
                path.append(prev[path[-1]])
            return path[::-1]
        done.add(i)
        for j, w in nbr[i].items():
            nd = d + w
            if nd < dist.get(j, math.inf):
                dist[j] = nd
                prev[j] = i
                heapq.heappush(heap, (nd, j))
    return None


def _roadmap(
    checker: ConfigChecker, nodes: Array, rng: np.random.Generator, deadline: float
) -> tuple[Array | None, int]:
    """Lazy PRM; nodes[0] = start, nodes[1] = goal (both valid)."""
    checked = 0
    known: dict[tuple[int, int], bool] = {}
    while time.perf_counter() < deadline:
        extra = checker.sample_uniform(rng, 256)
        checked += len(extra)
        nodes = np.vstack([nodes, extra[checker.valid(extra)]])
        N = len(nodes)
        w = np.abs(nodes[:, None, :] - nodes[None, :, :]) @ checker.reach  # point-motion metric, mm
        np.fill_diagonal(w, np.inf)
        kk = min(_K, N - 1)
        near = np.argpartition(w, kk - 1, axis=1)[:, :kk] if kk > 0 else np.zeros((N, 0), dtype=int)
        nbr: list[dict[int, float]] = [dict() for _ in range(N)]
        for i in range(N):
            for j in near[i]:
                j = int(j)
                key = (min(i, j), max(i, j))
                if known.get(key) is False:
                    continue
                nbr[i][j] = nbr[j][i] = float(w[i, j])
        while time.perf_counter() < deadline:
            route = _dijkstra(nbr, 0, 1)
            if route is None:
                break
            pairs = [(min(a, b), max(a, b)) for a, b in itertools.pairwise(route)]
            todo = [p for p in pairs if p not in known]
            if todo:
                ia = np.array([p[0] for p in todo])
                ib = np.array([p[1] for p in todo])
                ok = checker.edges_valid(nodes[ia], nodes[ib])
                for p, v in zip(todo, ok, strict=True):
                    known[p] = bool(v)
                    if not v:
                        nbr[p[0]].pop(p[1], None)
                        nbr[p[1]].pop(p[0], None)
            if all(known[p] for p in pairs):
                return nodes[route], checked
    return None, checked


def plan_snakeik(
    checker: ConfigChecker, start: Array, goal: Array, *, timeout_s: float, rng: np.random.Generator
) -> SearchResult:
    """Plan from ``start`` to ``goal`` (both valid, rad) within ``timeout_s`` seconds."""
    deadline = time.perf_counter() + timeout_s
    if bool(checker.edges_valid(start[None], goal[None])[0]):
        return SearchResult(np.stack([start, goal]), "direct", 0)
    checked = 0
    samples = [start[None], goal[None]]
    spread = float(np.linalg.norm(goal - start)) / 4.0 + 0.2
    for r in range(_ROUNDS):
        if time.perf_counter() > deadline:
            break
        path, c = _detour(checker, start, goal, rng, spread * 2.0**r, r > 0)
        checked += c
        if path is not None:
            return SearchResult(path, "detour", checked)
    path, c = _roadmap(checker, np.vstack(samples), rng, deadline)
    checked += c
    if path is not None:
        return SearchResult(path, "roadmap", checked)
    return SearchResult(np.empty((0, checker.n)), "", checked)
