"""Benchmark of mesh obstacles: capsule clearance beside coal, a 4-link module among 5 organ meshes, and the
exact solver's clearance criterion on a mesh scene beside the same scene with spheres.

Run from the repository root::

    python benchmarks/bench_anatomy.py            # 2,000 capsules per mesh
    python benchmarks/bench_anatomy.py --quick    # 300

Meshes: a bumpy icosphere (radius 30 mm, a radial ripple of 8 %) with 1,280 and 20,480 triangles.
Capsules: links of length 53.12 mm, radius 3 mm, centred uniformly in the mesh's box grown by 30 mm, random
directions, seeded; the rows report the links clear of the organ (both ends outside by trimesh's ray test,
coal's distance > 0), where coal and snakeik measure the same thing.

* snakeik exact: ``MeshObstacle.capsule_clearance`` (one batch call, the per-link time is the call's time
  divided by the links);
* snakeik tree, conservative: the same with ``tolerance_mm=0.1``;
* snakeik field: ``MeshObstacle.capsule_lower_bound`` (the distance field; its build time reported apart);
* coal 3: ``coal.distance`` of a ``Capsule`` and a ``BVHModelOBBRSS``, one Python call per link (so the
  time includes coal's Python binding, about a microsecond or two per call here), GJK tolerance 1e-12.

Then a 4-link module (paper-4link) at 2,000 random configurations among five 5,120-triangle organs placed
around its workspace: every link against every organ, exact and by the fields.  Then
``snakeik.solve(..., criterion="clearance")`` for 400 targets in the ``abdomen_demo`` scene (three organs
from a label map and an STL), and the same targets with each organ replaced by a sphere of its smallest
semi-axis (``snakeik.safety.phantom``).

With ``--callgrind`` it also counts instructions (noise-free) per link against the 20,480-triangle organ:
the exact query and the field bound each run in a child process under ``valgrind --tool=callgrind`` with
N1 = 200 and N2 = 1,200 clear links; instructions per link = (I(N2) - I(N1)) / (N2 - N1), which removes the
start-up, the mesh and the field builds (the same in both runs).

Writes ``benchmarks/results/anatomy.json`` and ``anatomy.md``.  Timings on a 2-core shared machine are
noisy: compare the rows of one run.
"""

from __future__ import annotations

import argparse
import json
import time
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from _core_common import callgrind_total, machine

import snakeik
from snakeik.safety.meshes import MeshObstacle

OUT = Path(__file__).resolve().parent / "results"


def bumpy(
    subdivisions: int, radius: float = 30.0, center: tuple[float, ...] = (0.0, 0.0, 0.0)
) -> MeshObstacle:
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.asarray(m.vertices)
    r = radius * (1.0 + 0.08 * np.sin(4.0 * v[:, 0]) * np.cos(3.0 * v[:, 1]))
    return MeshObstacle(v * r[:, None] + np.asarray(center), np.asarray(m.faces), f"bumpy{len(m.faces)}")


def capsules(mesh: MeshObstacle, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lo, hi = mesh.bounds
    mid = rng.uniform(lo - 30.0, hi + 30.0, (n, 3))
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return np.stack([mid - 26.56 * d, mid + 26.56 * d], axis=1)


def coal_model(mesh: MeshObstacle) -> Any:
    import coal

    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(mesh.faces), len(mesh.vertices))
    bvh.addVertices(np.asarray(mesh.vertices))
    bvh.addTriangles(np.asarray(mesh.faces))
    bvh.endModel()
    return bvh


def coal_distances(bvh: Any, caps: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    import coal

    req = coal.DistanceRequest()
    req.gjk_tolerance = 1e-12
    shape = coal.Capsule(radius, 53.12)
    frames = []
    for a, b in caps:
        z = (b - a) / np.linalg.norm(b - a)
        x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        frames.append(coal.Transform3s(np.column_stack([x, np.cross(z, x), z]), 0.5 * (a + b)))
    identity = coal.Transform3s()
    out = np.empty(len(caps))
    t0 = time.perf_counter()
    for i, tf in enumerate(frames):
        out[i] = coal.distance(shape, tf, bvh, identity, req, coal.DistanceResult())
    return out, (time.perf_counter() - t0) / len(caps)


def per_link(fn: Any, caps: np.ndarray, repeats: int = 3) -> float:
    """Seconds per link of ``fn(caps, 3.0)`` (the best of ``repeats`` calls on the whole batch)."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(caps, 3.0)
        best = min(best, time.perf_counter() - t0)
    return best / len(caps)


def bench_pairs(n: int) -> list[dict[str, Any]]:
    import trimesh

    rows = []
    for sub in (3, 5):
        mesh = bumpy(sub)
        caps = capsules(mesh, n, seed=sub)
        tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
        inside = tm.contains(caps.reshape(-1, 3)).reshape(-1, 2).any(axis=1)
        theirs_all, _ = coal_distances(coal_model(mesh), caps, 3.0)
        clear = caps[(~inside) & (theirs_all > 0.0)]
        t0 = time.perf_counter()
        field = mesh.field
        build = time.perf_counter() - t0
        theirs, t_coal = coal_distances(coal_model(mesh), clear, 3.0)
        exact = mesh.capsule_clearance(clear, 3.0)[:, 0]
        fast = mesh.capsule_clearance(clear, 3.0, tolerance_mm=0.1)[:, 0]
        lower = mesh.capsule_lower_bound(clear, 3.0)[:, 0]
        rows.append(
            {
                "mesh": mesh.name,
                "triangles": len(mesh),
                "links_clear": len(clear),
                "exact_us": 1e6 * per_link(mesh.capsule_clearance, clear),
                "tree_fast_us": 1e6 * per_link(partial(mesh.capsule_clearance, tolerance_mm=0.1), clear),
                "field_us": 1e6 * per_link(mesh.capsule_lower_bound, clear),
                "coal_us": 1e6 * t_coal,
                "field_build_s": build,
                "field_nodes": int(field.node_count),
                "field_exact_nodes": int(field.exact_nodes),
                "max_abs_exact_minus_coal_mm": float(np.abs(exact - theirs).max()),
                "fast_above_coal": int((fast > theirs + 1e-9).sum()),
                "field_above_coal": int((lower > theirs + 1e-9).sum()),
                "max_field_gap_mm": float((exact - lower).max()),
                "max_fast_gap_mm": float((exact - fast).max()),
            }
        )
    return rows


def clear_links(mesh: MeshObstacle, n: int) -> np.ndarray:
    """``n`` links clear of ``mesh`` (both ends outside it by trimesh's ray test, distance > 0), seeded."""
    import trimesh

    caps = capsules(mesh, 3 * n, seed=11)
    tm = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    inside = tm.contains(caps.reshape(-1, 3)).reshape(-1, 2).any(axis=1)
    caps = caps[~inside]
    clear = caps[mesh.capsule_clearance(caps, 0.0)[:, 0] > 0.0]
    return clear[:n]


def cg_child(kind: str, count: int, links: str) -> None:
    """Under callgrind: build the 20,480-triangle organ and its field, then ``count`` link queries."""
    mesh = bumpy(5)
    _ = mesh.field
    caps = np.load(links)[:count]
    if kind == "exact":
        mesh.capsule_clearance(caps, 3.0)
    else:
        mesh.capsule_lower_bound(caps, 3.0)


def bench_callgrind() -> dict[str, float]:
    import tempfile

    mesh = bumpy(5)
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        links = Path(tmp) / "links.npy"
        np.save(links, clear_links(mesh, 1200))
        for kind in ("exact", "field"):
            totals = [
                callgrind_total(Path(__file__).resolve(), "--cg-child", kind, str(count), str(links))
                for count in (200, 1200)
            ]
            out[f"{kind}_instructions_per_link"] = (totals[1] - totals[0]) / 1000.0
    return out


def bench_module(n: int) -> dict[str, Any]:
    robot = snakeik.preset("paper-4link")
    centers = [
        (60.0, 60.0, 0.0),
        (-40.0, 70.0, 30.0),
        (70.0, -50.0, 20.0),
        (20.0, 0.0, 90.0),
        (0.0, -70.0, -60.0),
    ]
    organs = [bumpy(4, 22.0, c) for c in centers]
    for o in organs:
        _ = o.field
    rng = np.random.default_rng(5)
    pts = np.asarray(snakeik.fk_joints(robot, rng.uniform(-np.pi, np.pi, (n, 4))))

    def exact(p: np.ndarray) -> np.ndarray:
        return np.min([o.capsule_clearance(p, 3.0).min(axis=-1) for o in organs], axis=0)

    def field(p: np.ndarray) -> np.ndarray:
        return np.min([o.capsule_lower_bound(p, 3.0).min(axis=-1) for o in organs], axis=0)

    e, f = exact(pts), field(pts)
    return {
        "organs": len(organs),
        "triangles_each": len(organs[0]),
        "configurations": n,
        "exact_us_per_configuration": 1e6 * per_link(lambda p, _r: exact(p), pts),
        "field_us_per_configuration": 1e6 * per_link(lambda p, _r: field(p), pts),
        "field_above_exact": int((f > e + 1e-9).sum()),
        "colliding_configurations": int((e <= 0).sum()),
    }


def bench_criterion(n: int) -> dict[str, Any]:
    from snakeik.safety import phantom
    from snakeik.safety.scene import load_scene

    sc = load_scene("abdomen_demo")
    robot = sc.make_robot()
    t0 = time.perf_counter()
    for m in sc.meshes:
        _ = m.field
    build = time.perf_counter() - t0
    reg = sc.registration
    assert reg is not None
    by_name = {o.name: o for o in phantom.ORGANS}
    centers = np.array([reg.apply(np.asarray(by_name[m.name].center)) for m in sc.meshes])
    radii = np.array([min(by_name[m.name].axes) for m in sc.meshes])
    rng = np.random.default_rng(6)
    targets = snakeik.fk(robot, rng.uniform(-np.pi, np.pi, (n, 4)))
    times: dict[str, float] = {}
    for label, obs in (("meshes", sc.obstacles), ("spheres", (centers, radii))):
        best = np.inf
        for _ in range(3):
            t1 = time.perf_counter()
            res = snakeik.solve(robot, targets, criterion="clearance", obstacles=obs)
            best = min(best, time.perf_counter() - t1)
        times[label] = best / n
        assert res.success.all()
    return {
        "targets": n,
        "field_build_s": build,
        "meshes_ms_per_target": 1e3 * times["meshes"],
        "spheres_ms_per_target": 1e3 * times["spheres"],
        "ratio": times["meshes"] / times["spheres"],
    }


def markdown(out: dict[str, Any]) -> str:
    lines = [
        "# Mesh obstacles (`python benchmarks/bench_anatomy.py`)",
        "",
        f"Machine: {out['machine']['processor']}, {out['machine']['cpus']} CPUs; {out['machine']['note']}.",
        "",
        "## One link (53.12 mm capsule, radius 3 mm) against one organ, links clear of it",
        "",
        "| mesh | triangles | links | snakeik exact µs | tree 0.1 mm µs | field µs | coal µs |"
        " field build s | max exact-coal mm | fast > coal | field > coal | max field gap mm |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in out["pairs"]:
        lines.append(
            f"| {r['mesh']} | {r['triangles']} | {r['links_clear']} | {r['exact_us']:.1f} |"
            f" {r['tree_fast_us']:.1f} | {r['field_us']:.2f} | {r['coal_us']:.1f} |"
            f" {r['field_build_s']:.2f} |"
            f" {r['max_abs_exact_minus_coal_mm']:.1e} | {r['fast_above_coal']} | {r['field_above_coal']} |"
            f" {r['max_field_gap_mm']:.2f} |"
        )
    m = out["module"]
    c = out["criterion"]
    lines += [
        "",
        f"## paper-4link among {m['organs']} organs of {m['triangles_each']} triangles"
        f" ({m['configurations']} configurations)",
        "",
        f"- exact: {m['exact_us_per_configuration']:.1f} µs per configuration; fields: "
        f"{m['field_us_per_configuration']:.1f} µs; field above exact: {m['field_above_exact']}",
        "",
        f'## `criterion="clearance"` on abdomen_demo ({c["targets"]} targets)',
        "",
        f"- meshes: {c['meshes_ms_per_target']:.2f} ms per target; the same organs as spheres: "
        f"{c['spheres_ms_per_target']:.3f} ms; ratio {c['ratio']:.1f};"
        f" field build {c['field_build_s']:.2f} s (once)",
        "",
    ]
    if "callgrind" in out:
        g = out["callgrind"]
        lines += [
            "## Instructions per link, 20,480-triangle organ (callgrind, noise-free)",
            "",
            f"- exact: {g['exact_instructions_per_link']:,.0f};"
            f" field bound: {g['field_instructions_per_link']:,.0f}",
            "",
        ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--quick", action="store_true", help="300 links per mesh, 300 configurations, 100 targets"
    )
    ap.add_argument("--callgrind", action="store_true", help="also count instructions per link (valgrind)")
    ap.add_argument("--cg-child", nargs=3, metavar=("KIND", "COUNT", "LINKS"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.cg_child:
        cg_child(args.cg_child[0], int(args.cg_child[1]), args.cg_child[2])
        return
    n = 300 if args.quick else 2000
    out: dict[str, Any] = {
        "machine": machine(),
        "pairs": bench_pairs(n),
        "module": bench_module(300 if args.quick else 2000),
        "criterion": bench_criterion(100 if args.quick else 400),
    }
    if args.callgrind:
        out["callgrind"] = bench_callgrind()
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "anatomy.json").write_text(json.dumps(out, indent=2))
    text = markdown(out)
    (OUT / "anatomy.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
