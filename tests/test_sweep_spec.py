"""Sweep specs (issue #17): parsing, one-line errors naming the key, hypothesis fuzz of the validation."""

from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from fuzz_strategies import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from snakeik.sweep.designs import PAPER_DESIGN, Design, enumerate_designs
from snakeik.sweep.spec import SpecError, load_spec, parse_spec

BIN = Path(sys.executable).parent

GOOD: dict[str, Any] = {
    "name": "t",
    "seed": 1,
    "scenes": ["paper_fig9"],
    "design": {
        "connecting_mm": [9.0, 11.0],
        "proper_mm": {"start": 45.0, "stop": 55.0, "num": 3},
        "lead_links": [4],
        "joint_limit_rad": 3.141592653589793,
        "link_radius_mm": {"start": 2.0, "stop": 3.0, "step": 0.5},
    },
    "targets": {"type": "box", "lo": [0.0, -50.0, -50.0], "hi": [90.0, 50.0, 50.0], "shape": [4, 4, 4]},
    "metrics": {"clearance_mm": 1.0, "dexterity_rad": 0.5, "torque": True},
    "execution": {"task_seconds": 0.5},
}


def test_good_spec_parses() -> None:
    spec = parse_spec(GOOD)
    assert spec.values["proper_mm"] == (45.0, 50.0, 55.0)
    assert spec.values["link_radius_mm"] == (2.0, 2.5, 3.0)
    assert spec.values["joint_limit_rad"] == (math.pi,)
    assert len(spec.designs()) == 2 * 3 * 3  # one scene
    assert len(spec.targets.targets()) == 64
    assert spec.metrics.torque and spec.execution.task_seconds == 0.5
    spec.validate_runnable()  # every 4-link design is supported; the torque model is here


def _mutated(path: tuple[str, ...], value: object) -> dict[str, Any]:
    d = copy.deepcopy(GOOD)
    node = d
    for k in path[:-1]:
        node = node[k]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


_DELETE = object()

BAD = [
    (("design", "proper_mm"), [50.0, -1.0], "design.proper_mm[1]: must be > 0 mm"),
    (("design", "lead_links"), [4, 2.5], "design.lead_links[1]: must be an integer number of links"),
    (("design", "joint_limit_rad"), 4.0, "design.joint_limit_rad: must be in (0, pi]"),
    (("design", "connecting_mm"), [], "design.connecting_mm: must not be an empty list"),
    (
        ("design", "connecting_mm"),
        {"start": 1.0, "stop": 0.0, "num": 2},
        "design.connecting_mm.stop: must be >=",
    ),
    (
        ("design", "connecting_mm"),
        {"start": 1.0, "stop": 2.0},
        "design.connecting_mm: a range needs exactly one",
    ),
    (("design", "connecting_mm"), "eleven", "design.connecting_mm: must be a number"),
    (("design", "connecting_mm"), [True], "design.connecting_mm[0]: must be a number"),
    (("design", "lenght_mm"), [1.0], "design.lenght_mm: unknown key"),
    (("design", "on_unsupported"), "skip", "design.on_unsupported: must be one of"),
    (("targets", "type"), "cube", "targets.type: must be one of"),
    (("targets", "shape"), [4, 4], "targets.shape: must be 3 integers"),
    (("targets", "shape"), [4, 0, 4], "targets.shape[1]: must be an integer in [1,"),
    (("targets", "hi"), [90.0, -60.0, 50.0], "targets.hi[1]: must be >= targets.lo[1]"),
    (("targets", "lo"), _DELETE, "targets.lo: is required for type 'box'"),
    (("targets", "radius"), 3.0, "targets.radius: unknown key"),
    (("targets",), _DELETE, "targets: is required"),
    (("metrics", "clearance_mm"), -1.0, "metrics.clearance_mm: must be >= 0"),
    (("metrics", "dexterity_rad"), 7.0, "metrics.dexterity_rad: must be <= 2 pi"),
    (("metrics", "torque"), "yes", "metrics.torque: must be true or false"),
    (("metrics", "tol_mm"), float("nan"), "metrics.tol_mm: must be finite"),
    (
        ("metrics", "mass"),
        {"tube_outer_radius_mm": 4.0},
        "metrics.mass.tube_outer_radius_mm: is the design's",
    ),
    (("metrics", "mass"), {"tube_density_kg_m3": -2.0}, "metrics.mass.tube_density_kg_m3: must be >= 0"),
    (("execution", "retries"), -1, "execution.retries: must be an integer in [0, 100]"),
    (("execution", "task_seconds"), 0, "execution.task_seconds: must be > 0"),
    (("scenes",), ["no_such_scene"], "scenes[0]: scene file not found"),
    (("scenes",), ["paper_fig9", "paper_fig9"], "scenes[1]: scene 'paper_fig9' is listed twice"),
    (("scenes",), [], "metrics.clearance_mm: needs at least one scene"),
    (("seed",), -3, "seed: must be an integer in [0,"),
    (("extra",), 1, "extra: unknown key"),
]


@pytest.mark.parametrize(("path", "value", "message"), BAD)
def test_bad_specs_name_the_key(path: tuple[str, ...], value: object, message: str) -> None:
    with pytest.raises(SpecError) as info:
        parse_spec(_mutated(path, value), source="sweep.toml")
    text = str(info.value)
    assert "\n" not in text
    assert text.startswith(f"sweep.toml: {message}"), text


def test_unsupported_designs_are_a_validation_error_or_a_status(tmp_path: Path) -> None:
    d = _mutated(("design", "lead_links"), [3, 4])
    spec = parse_spec(d, source="s.toml")
    with pytest.raises(
        SpecError, match=r"^s\.toml: design: 18 of 36 designs cannot be solved .*lead_links=3"
    ):
        spec.validate_runnable()
    d["design"]["on_unsupported"] = "report"
    spec = parse_spec(d)
    spec.validate_runnable()
    assert len(spec.unsupported()) == 18
    assert all("3 links" in r for r in spec.unsupported().values())


def test_cli_errors_are_one_line(tmp_path: Path) -> None:
    box = '[targets]\ntype="box"\nlo=[0,0,0]\nhi=[1,1,1]\nshape=[1,1,1]\n'
    cases = {
        "bad.toml": ("[design]\nproper_mm = [-1.0]\n" + box, "design.proper_mm[0]"),
        "syntax.toml": ("[design\n", "cannot parse TOML"),
        "unsupported.toml": ("[design]\nlead_links = [5]\n" + box, "design: 1 of 1 designs"),
    }
    for name, (text, needle) in cases.items():
        (tmp_path / name).write_text(text)
        done = subprocess.run(
            [
                str(BIN / "snakeik"),
                "sweep",
                str(tmp_path / name),
                "--out",
                str(tmp_path / "o"),
                "--workers",
                "0",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert done.returncode == 2, done.stderr
        assert done.stderr.count("\n") == 1 and needle in done.stderr, done.stderr
        assert done.stderr.startswith("snakeik sweep: error: ")
    missing = subprocess.run(
        [str(BIN / "snakeik"), "sweep", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert missing.returncode == 2 and "not found" in missing.stderr and missing.stderr.count("\n") == 1


def test_check_prints_what_would_run(tmp_path: Path) -> None:
    import json

    (tmp_path / "s.json").write_text(json.dumps(GOOD))
    done = subprocess.run(
        [str(BIN / "snakeik"), "sweep", str(tmp_path / "s.json"), "--out", str(tmp_path / "o"), "--check"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 0, done.stderr
    assert "18 designs (1 scenes), 64 targets each, 0 unsupported" in done.stdout
    assert not (tmp_path / "o").exists()


def test_example_spec_is_valid() -> None:
    example = Path(__file__).resolve().parents[1] / "docs" / "examples" / "sweep.toml"
    spec = load_spec(example)
    spec.validate_runnable()
    assert len(spec.designs()) == 300
    assert any(d.is_paper for d in spec.designs())


# --------------------------------------------------------------------- designs and keys
def test_design_keys_are_stable_and_distinct() -> None:
    assert PAPER_DESIGN.key == "8a27acac8caf6104"  # fixed: a key must never change between versions
    assert Design(connecting_mm=11.0000001).key != PAPER_DESIGN.key
    assert Design(scene="paper_fig9").key != PAPER_DESIGN.key
    designs = enumerate_designs({"lead_links": [2, 4, 4], "proper_mm": [50.0, 53.12]}, ["a", "b"])
    assert len(designs) == 8 == len({d.key for d in designs})  # the repeated 4 appears once
    assert [d.scene for d in designs[:2]] == ["a", "b"]  # scenes innermost
    sample = enumerate_designs({"proper_mm": list(range(1, 101))}, sample=10, seed=3)
    assert len(sample) == 10 and sample == enumerate_designs(
        {"proper_mm": list(range(1, 101))}, sample=10, seed=3
    )


def test_design_robot_is_the_paper_module() -> None:
    import numpy as np

    import snakeik

    r, p = PAPER_DESIGN.robot(), snakeik.preset("paper-4link")
    np.testing.assert_array_equal(r.a, p.a)
    np.testing.assert_array_equal(r.alpha, p.alpha)
    assert PAPER_DESIGN.is_paper and not Design(lead_links=2).is_paper
    staged = Design(insertion_travel_mm=30.0).robot(15.0)
    assert staged.insertion == 15.0 and list(staged.insertion_limits) == [0.0, 30.0]
    assert Design(insertion_travel_mm=30.0).stage_positions(3) == (0.0, 15.0, 30.0)


# --------------------------------------------------------------------- fuzz
_JUNK = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**70), 2**70),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.lists(st.floats(-1e3, 1e3), max_size=4),
    st.lists(st.integers(-5, 5), max_size=4),
    st.dictionaries(st.sampled_from(["start", "stop", "num", "step", "x"]), st.floats(-100, 100), max_size=4),
)
_PATHS = [
    (section, key) for section, table in GOOD.items() if isinstance(table, dict) for key in (*table, "junk")
] + [("name",), ("seed",), ("scenes",), ("design",), ("targets",), ("metrics",)]


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutations=st.lists(st.tuples(st.sampled_from(_PATHS), _JUNK), min_size=1, max_size=3))
def test_fuzz_validation_gives_a_spec_or_one_line_error(
    mutations: list[tuple[tuple[str, ...], object]],
) -> None:
    d = copy.deepcopy(GOOD)
    for path, value in mutations:
        node = d
        for k in path[:-1]:
            if not isinstance(node.get(k), dict):
                node[k] = {}
            node = node[k]
        node[path[-1]] = value
    try:
        spec = parse_spec(d, source="f.toml")
    except SpecError as exc:
        text = str(exc)
        assert "\n" not in text and text.startswith("f.toml: ")
        key = text.split(": ")[1]
        assert key  # names a key (or "top level")
        return
    assert len(spec.designs()) >= 1 and len(spec.targets.targets()) >= 1
