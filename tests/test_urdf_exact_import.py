"""URDF import exact or refused (issue #26 items 1, 4 and 9).

Nearly parallel joint axes (CAD noise such as ``axis xyz="1.69e-05 -5.8e-06 1"``) imported
into DH with ``d`` of 295,000 mm and a tip 0.35-0.53 mm off (14 mm on 8 joints), silently.
Now every import is compared with the URDF's own product of transforms and is either within
1e-6 mm of it or refused with one line naming the joint.  The reference here is this file's own
product of 4x4 matrices (written independently of :mod:`snakeik.model.urdf_chain`) and, for a
share of the chains, yourdfpy.

Also: DTDs and entities refused by the XML parser whatever the encoding (UTF-16 included), and
one-line warnings for a revolute joint without lower/upper and for a file written in mm.
"""

from __future__ import annotations

import io
import math
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import yourdfpy

import snakeik
from snakeik.cli import main as cli_main
from snakeik.model import from_urdf
from snakeik.model.urdf_import import URDFImportWarning

#: The issue's tolerance for an import, mm.
TOL_MM = 1e-6

# ------------------------------------------------------------------ building and evaluating URDFs


def chain_urdf(
    origins: list[str],
    axes: list[str],
    tip: str,
    rpys: list[str] | None = None,
    *,
    limit: str = '<limit lower="-3.14" upper="3.14" effort="1" velocity="1"/>',
    stage: tuple[str, str, str] | None = None,
) -> str:
    """Revolute joints j1..jn on links l0..ln, then a fixed ``tip``; ``stage`` = (origin, axis, limit)."""
    n = len(origins)
    parts = ['<robot name="noisy">', '<link name="l0"/>', '<link name="tip"/>']
    first = "l0"
    if stage is not None:
        parts.append('<link name="carriage"/>')
        parts.append(
            f'<joint name="stage" type="prismatic"><parent link="l0"/><child link="carriage"/>'
            f'<origin xyz="{stage[0]}"/><axis xyz="{stage[1]}"/>{stage[2]}</joint>'
        )
        first = "carriage"
    for i in range(n):
        parent = first if i == 0 else f"l{i}"
        rpy = rpys[i] if rpys else "0 0 0"
        parts.append(f'<link name="l{i + 1}"/>')
        parts.append(
            f'<joint name="j{i + 1}" type="revolute"><parent link="{parent}"/><child link="l{i + 1}"/>'
            f'<origin xyz="{origins[i]}" rpy="{rpy}"/><axis xyz="{axes[i]}"/>{limit}</joint>'
        )
    parts.append(
        f'<joint name="tip_joint" type="fixed"><parent link="l{n}"/><child link="tip"/>'
        f'<origin xyz="{tip}"/></joint></robot>'
    )
    return "\n".join(parts)


#: The issue's reproducer: three joints about ~z (CAD noise), a fixed tip.
REPRO = chain_urdf(
    ["0.008 0.019 0.002", "0.005 0.022 0.049", "0.014 -0.036 0.003"],
    ["1.69e-05 -5.8e-06 1", "-1.1e-06 3.9e-06 1", "-1.8e-06 4.6e-06 1"],
    "-0.004 0.005 0.025",
)


def _transform(xyz: np.ndarray, rpy: np.ndarray) -> np.ndarray:
    """URDF origin: translation, then fixed-axis roll-pitch-yaw (Rz(y) Ry(p) Rx(r)), mm."""
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    t = np.eye(4)
    t[:3, :3] = rz @ ry @ rx
    t[:3, 3] = xyz
    return t


def _axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotations (4x4) about ``axis`` by each of ``angle (m,)``, shape (m, 4, 4)."""
    u = axis / np.linalg.norm(axis)
    k = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    t = np.zeros((angle.size, 4, 4))
    t[:, 3, 3] = 1.0
    t[:, :3, :3] = np.eye(3) + np.sin(angle)[:, None, None] * k + (1 - np.cos(angle))[:, None, None] * (k @ k)
    return t


class Chain:
    """The URDF of :func:`chain_urdf` as numbers, and its FK by a plain product of 4x4 matrices."""

    def __init__(self, origins: np.ndarray, axes: np.ndarray, rpys: np.ndarray, tip: np.ndarray) -> None:
        self.origins, self.axes, self.rpys, self.tip = origins, axes, rpys, tip  # metres, rad

    def text(self) -> str:
        fmt = lambda v: " ".join(repr(float(x)) for x in v)  # noqa: E731 - shortest round-trip numerals
        return chain_urdf(
            [fmt(o) for o in self.origins],
            [fmt(a) for a in self.axes],
            fmt(self.tip),
            [fmt(r) for r in self.rpys],
        )

    def fk(self, q: np.ndarray) -> np.ndarray:
        """Tip (mm) for each row of ``q (m, n)``."""
        t = np.broadcast_to(np.eye(4), (q.shape[0], 4, 4))
        for k, (o, a, r) in enumerate(zip(self.origins, self.axes, self.rpys, strict=True)):
            t = t @ _transform(o * 1000.0, r) @ _axis_angle(a, q[:, k])
        return (t @ np.r_[self.tip * 1000.0, 1.0])[:, :3]


_ALIGNED = np.array([0.0, math.pi / 2, -math.pi / 2, math.pi])


def noisy_chain(rng: np.random.Generator, lo: float = 1e-7, hi: float = 1e-4) -> Chain:
    """2-8 revolute joints, axes ~z or ~x perturbed by lo..hi (log-uniform), random origins and rpy.

    Most rpy are CAD-aligned (multiples of pi/2, so consecutive axes are nearly parallel or nearly
    perpendicular); one in five is general. A third of the origin coordinates are 0 (nearly
    intersecting axes).
    """
    n = int(rng.integers(2, 9))
    origins = rng.uniform(-0.05, 0.05, (n, 3))
    origins[rng.random((n, 3)) < 0.3] = 0.0
    axes = np.empty((n, 3))
    rpys = np.empty((n, 3))
    for i in range(n):
        base = np.array([0.0, 0.0, 1.0]) if rng.random() < 0.5 else np.array([1.0, 0.0, 0.0])
        noise = 10 ** rng.uniform(math.log10(lo), math.log10(hi)) * rng.uniform(-1, 1, 3)
        axes[i] = base + noise * (base == 0)
        general = rng.random() < 0.2
        rpys[i] = (
            rng.uniform(-math.pi, math.pi, 3) if general else rng.choice(_ALIGNED, 3) * (rng.random(3) < 0.4)
        )
    return Chain(origins, axes, rpys, rng.uniform(-0.03, 0.03, 3))


def _import(text: str, **kwargs: object) -> tuple[snakeik.Robot, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        robot = from_urdf(text, **kwargs)  # type: ignore[arg-type]
    return robot, [str(w.message) for w in caught if issubclass(w.category, URDFImportWarning)]


def _yourdfpy_tips(text: str, q: np.ndarray, tip: str = "tip", base: str = "l0") -> np.ndarray:
    u = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)
    out = np.empty((q.shape[0], 3))
    for row, qi in enumerate(q):
        u.update_cfg(qi)
        out[row] = u.get_transform(tip, base)[:3, 3] * 1000.0
    return out


# ------------------------------------------------------------------ item 1: the reproducer


def _repro_chain() -> Chain:
    return Chain(
        np.array([[0.008, 0.019, 0.002], [0.005, 0.022, 0.049], [0.014, -0.036, 0.003]]),
        np.array([[1.69e-05, -5.8e-06, 1], [-1.1e-06, 3.9e-06, 1], [-1.8e-06, 4.6e-06, 1]]),
        np.zeros((3, 3)),
        np.array([-0.004, 0.005, 0.025]),
    )


def test_reproducer_imports_exactly() -> None:
    robot, warned = _import(REPRO)
    q = np.random.default_rng(26).uniform(-math.pi, math.pi, (300, 3))
    got = snakeik.fk(robot, q)
    assert np.abs(got - _repro_chain().fk(q)).max() <= TOL_MM  # was 0.53 mm
    assert np.abs(got[:60] - _yourdfpy_tips(REPRO, q[:60])).max() <= TOL_MM
    # exact DH of these axes has far common normals; the import says so, in one line
    assert len(warned) == 1 and "\n" not in warned[0]
    assert "URDF joint 'j2'" in warned[0] and "-295145 mm" in warned[0] and "tol_mm=" in warned[0]


def test_reproducer_with_the_suggested_tolerance_has_bounded_d() -> None:
    _, warned = _import(REPRO)
    suggested = float(warned[0].split("tol_mm=")[1].split()[0])
    assert 1e-4 < suggested < 1e-2  # the parallel construction is off by ~1e-3 mm here
    robot, again = _import(REPRO, tol_mm=suggested)
    assert again == []
    assert np.abs(robot.d).max() < 100.0  # the joint heights of the file, not 295,000 mm
    q = np.random.default_rng(1).uniform(-math.pi, math.pi, (300, 3))
    err = np.abs(snakeik.fk(robot, q) - _repro_chain().fk(q)).max()
    assert 1e-6 < err <= suggested  # no longer exact: within what was asked for


def test_a_chain_float64_dh_cannot_hold_is_refused_naming_the_joint() -> None:
    # 1e-8 rad between two axes 100 mm apart: the exact common normal is 1e10 mm away (float64
    # FK through it loses ~1e-5 mm), taken as parallel they are ~5e-6 mm off: neither holds 1e-6
    text = chain_urdf(["0 0 0", "0.1 0 0.05", "0.1 0 0"], ["0 0 1", "1e-8 0 1", "0 0 1"], "0.1 0 0.1")
    with pytest.raises(ValueError, match=r"^URDF joint 'j2': the imported DH robot is .* mm off") as info:
        from_urdf(text)
    msg = str(info.value)
    assert "\n" not in msg and "tol_mm = 1e-06 mm" in msg and "1e-08 rad from parallel" in msg
    robot, _ = _import(text, tol_mm=1e-4)  # accepted when asked for less
    q = np.random.default_rng(2).uniform(-math.pi, math.pi, (100, 3))
    chain = Chain(
        np.array([[0, 0, 0], [0.1, 0, 0.05], [0.1, 0, 0]]),
        np.array([[0, 0, 1], [1e-8, 0, 1], [0, 0, 1.0]]),
        np.zeros((3, 3)),
        np.array([0.1, 0, 0.1]),
    )
    assert np.abs(snakeik.fk(robot, q) - chain.fk(q)).max() <= 1e-4


# ------------------------------------------------------------------ item 1: 300 noisy chains


def _noisy_chains(count: int, seed: int) -> tuple[float, int, int, int]:
    """(worst |FK - URDF| mm, refused, far-frame warnings, chains compared with yourdfpy)."""
    rng = np.random.default_rng(seed)
    worst, refused, far, checked = 0.0, 0, 0, 0
    for k in range(count):
        chain = noisy_chain(rng)
        text = chain.text()
        try:
            robot, warned = _import(text)
        except ValueError as exc:
            assert "\n" not in str(exc) and " mm off the URDF" in str(exc)
            refused += 1
            continue
        far += bool(warned)
        n = chain.origins.shape[0]
        q = rng.uniform(-math.pi, math.pi, (40, n))
        got = snakeik.fk(robot, q)
        worst = max(worst, float(np.abs(got - chain.fk(q)).max()))
        if k % 15 == 0:  # yourdfpy is slow to load: every 15th chain
            worst = max(worst, float(np.abs(got[:10] - _yourdfpy_tips(text, q[:10])).max()))
            checked += 1
    return worst, refused, far, checked


def test_300_noisy_chains_import_exactly() -> None:
    worst, refused, far, checked = _noisy_chains(300, seed=2026)
    # noise of 1e-7..1e-4 rad: every chain is representable in DH within float64, none refused
    assert refused == 0
    assert worst <= TOL_MM, f"{worst:.3g} mm"
    assert far > 100 and checked == 20  # most have nearly parallel axes; yourdfpy saw 20


@pytest.mark.slow
def test_3000_noisy_chains_import_exactly() -> None:
    worst, refused, _, _ = _noisy_chains(3000, seed=7)
    assert refused == 0
    assert worst <= TOL_MM, f"{worst:.3g} mm"


def test_tinier_noise_is_exact_or_refused() -> None:
    # 1e-10..1e-7 rad: the band where float64 DH can hold neither construction for some chains;
    # every import is still within 1e-6 mm, the rest refused (counted, not hidden)
    rng = np.random.default_rng(11)
    refused = 0
    for _ in range(60):
        chain = noisy_chain(rng, 1e-10, 1e-7)
        try:
            robot, _ = _import(chain.text())
        except ValueError as exc:
            assert "\n" not in str(exc) and "rad from parallel" in str(exc)
            refused += 1
            continue
        q = rng.uniform(-math.pi, math.pi, (30, chain.origins.shape[0]))
        assert np.abs(snakeik.fk(robot, q) - chain.fk(q)).max() <= TOL_MM
    assert refused < 20  # measured 31 of 300 at this band (about 10 %)


def test_nearly_intersecting_axes_import_exactly() -> None:
    # perpendicular axes whose common normal is 1e-12 .. 1e-3 mm long
    for gap in (0.0, 1e-15, 1e-12, 1e-9, 1e-6):
        text = chain_urdf(
            ["0 0 0", f"0 {gap!r} 0.03", "0.02 0 0"],
            ["0 0 1", "1 0 0", "0 1e-6 1"],
            "0.01 0.01 0.01",
            ["0 0 0", "0 0 0", "0.3 0 0"],
        )
        robot, _ = _import(text)
        q = np.random.default_rng(3).uniform(-math.pi, math.pi, (200, 3))
        want = _yourdfpy_tips(text, q[:20])
        assert np.abs(snakeik.fk(robot, q[:20]) - want).max() <= TOL_MM
        assert np.abs(robot.d).max() < 1e3 and np.abs(robot.a).max() < 1e3


# ------------------------------------------------------------------ item 1: the insertion stage


def _stage_text(axis: str) -> str:
    return chain_urdf(
        ["0.002 0.001 0", "0.01 0 0.04", "0 0.02 0.03"],
        ["0 0 1", "2e-6 -3e-6 1", "1 0 0"],
        "0.01 0 0.02",
        stage=("0.01 0 0", axis, '<limit lower="-0.02" upper="0.2" effort="1" velocity="1"/>'),
    )


def test_stage_positions_are_checked_too() -> None:
    text = _stage_text("1 0 0")
    robot, _ = _import(text)
    assert robot.insertion_limits.tolist() == [-20.0, 200.0]
    rng = np.random.default_rng(4)
    u = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=False)
    for _ in range(50):
        q, s = rng.uniform(-math.pi, math.pi, 3), rng.uniform(-20.0, 200.0)
        u.update_cfg(np.r_[s / 1000.0, q])
        want = u.get_transform("tip", "l0")[:3, 3] * 1000.0
        assert np.abs(snakeik.fk(robot.with_insertion(s), q) - want).max() <= TOL_MM


def test_stage_axis_a_little_off_perpendicular_is_refused_naming_the_stage() -> None:
    # cos = 1e-7 between stage and joint 1: 220 mm of travel moves the arm 2e-5 mm off the model
    with pytest.raises(ValueError, match=r"^URDF joint 'stage': the imported DH robot is .* mm off") as info:
        from_urdf(_stage_text("1 0 1e-7"))
    assert "\n" not in str(info.value)
    robot, _ = _import(_stage_text("1 0 1e-7"), tol_mm=1e-4)
    assert robot.n == 3


def test_tol_mm_is_validated() -> None:
    for bad in (0.0, -1e-6, math.nan, math.inf):
        with pytest.raises(ValueError, match=r"^tol_mm must be a positive finite length"):
            from_urdf(REPRO, tol_mm=bad)
    for wrong in (True, "1e-6", None):
        with pytest.raises(TypeError, match=r"^tol_mm must be a number"):
            from_urdf(REPRO, tol_mm=wrong)  # type: ignore[arg-type]


def test_exported_robots_import_without_warning() -> None:
    # snakeik's own files: exact, bounded, no warning (warnings are errors here)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for name in ("paper-4link", "snake-6module", "table1-2module"):
            robot = (
                snakeik.preset(name).with_insertion(10.0) if name == "snake-6module" else snakeik.preset(name)
            )
            back = from_urdf(robot.to_urdf(), insertion=robot.insertion)
            q = np.random.default_rng(5).uniform(-1, 1, (100, robot.n))
            assert np.abs(snakeik.fk(back, q) - snakeik.fk(robot, q)).max() <= 1e-9


# ------------------------------------------------------------------ item 4: entities in any encoding

_LAUGHS = (
    '<?xml version="1.0" encoding="{enc}"?>\n'
    '<!DOCTYPE robot [<!ENTITY a "ha"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">'
    '<!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;"><!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">'
    '<!ENTITY e "&d;&d;&d;&d;&d;&d;&d;&d;&d;&d;"><!ENTITY f "&e;&e;&e;&e;&e;&e;&e;&e;&e;&e;">]>\n'
    '<robot name="&f;"><link name="l0"/></robot>'
)


@pytest.mark.parametrize(
    ("label", "data"),
    [
        ("utf-16 LE with BOM", b"\xff\xfe" + _LAUGHS.format(enc="UTF-16").encode("utf-16-le")),
        ("utf-16 BE with BOM", b"\xfe\xff" + _LAUGHS.format(enc="UTF-16").encode("utf-16-be")),
        ("utf-16 LE without BOM", _LAUGHS.format(enc="UTF-16LE").encode("utf-16-le")),
        ("utf-8", _LAUGHS.format(enc="UTF-8").encode("utf-8")),
        ("utf-8 with BOM", b"\xef\xbb\xbf" + _LAUGHS.format(enc="UTF-8").encode("utf-8")),
        ("text", _LAUGHS.format(enc="UTF-8")),
    ],
)
def test_billion_laughs_refused_in_any_encoding(label: str, data: str | bytes, tmp_path: Path) -> None:
    path = tmp_path / "laughs.urdf"
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    for source in (data, path):
        start = time.perf_counter()
        with pytest.raises(ValueError, match=r"^URDF: <!DOCTYPE robot> with a DTD is not supported") as info:
            from_urdf(source)
        assert "\n" not in str(info.value) and "ENTITY" in str(info.value), label
        assert time.perf_counter() - start < 1.0  # refused before anything expands


def test_external_dtd_and_undeclared_entities_refused() -> None:
    external = '<?xml version="1.0"?><!DOCTYPE robot SYSTEM "file:///etc/passwd"><robot/>'
    with pytest.raises(ValueError, match=r"^URDF: <!DOCTYPE robot> with a DTD"):
        from_urdf(external)
    with pytest.raises(ValueError, match=r"^URDF is not well-formed XML: undefined entity"):
        from_urdf('<robot name="&x;"><link name="a"/></robot>')


def test_utf16_urdf_without_dtd_still_imports() -> None:
    text = snakeik.preset("paper-4link").to_urdf()
    data = text.replace('encoding="UTF-8"', 'encoding="UTF-16"').replace("encoding='UTF-8'", "")
    robot = from_urdf(b"\xff\xfe" + data.encode("utf-16-le"))
    assert robot.n == 4
    # a bare <!DOCTYPE robot> (no DTD) is harmless and accepted
    assert from_urdf(text.replace("<robot", "<!DOCTYPE robot>\n<robot", 1)).n == 4


# ------------------------------------------------------------------ item 9: plausibility warnings


def test_revolute_joint_without_lower_upper_warns_it_is_locked() -> None:
    text = REPRO.replace(
        '<limit lower="-3.14" upper="3.14" effort="1" velocity="1"/>', '<limit effort="1" velocity="1"/>', 1
    )
    with pytest.warns(URDFImportWarning) as record:
        robot = from_urdf(text, tol_mm=0.01)
    msgs = [str(w.message) for w in record if "<limit>" in str(w.message)]
    assert len(msgs) == 1 and "\n" not in msgs[0]
    assert msgs[0].startswith("URDF joint 'j1': <limit> has no lower or upper; imported locked at [0, 0] rad")
    assert robot.limits[0].tolist() == [0.0, 0.0]
    text = REPRO.replace('<limit lower="-3.14" upper="3.14"', '<limit upper="1.5"', 1)
    with pytest.warns(
        URDFImportWarning, match=r"^URDF joint 'j1': <limit> has no lower; imported with a range"
    ):
        from_urdf(text, tol_mm=0.01)


def test_file_in_mm_warns_naming_the_joint() -> None:
    text = chain_urdf(["0 0 0", "11 0 0", "0 9 0"], ["0 0 1", "0 1 0", "1 0 0"], "5 0 0")  # mm, not m
    with pytest.warns(URDFImportWarning) as record:
        robot = from_urdf(text)
    msgs = [str(w.message) for w in record]
    assert msgs == [
        "URDF joint 'j2': origin is 11000 mm from its parent link (and 2 more), more than 2000 mm: "
        "is the file in mm? URDF lengths are metres"
    ]
    assert robot.a.max() > 5000.0  # imported as written: a warning, not a refusal
    stage = _stage_text("1 0 0").replace('upper="0.2"', 'upper="200"').replace('"2e-6 -3e-6 1"', '"0 0 1"')
    with pytest.warns(URDFImportWarning, match=r"^URDF joint 'stage': stage travel is 200020 mm"):
        from_urdf(stage)


def test_plausible_files_do_not_warn() -> None:
    text = chain_urdf(["0 0 0", "0.011 0 0", "0 0.009 0"], ["0 0 1", "0 1 0", "1 0 0"], "0.005 0 0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert from_urdf(text).n == 3
        assert from_urdf(_stage_text("1 0 0").replace('"2e-6 -3e-6 1"', '"0 0 1"')).n == 3


def test_cli_prints_each_warning_as_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "noisy.urdf"
    src.write_text(
        REPRO.replace(
            '<limit lower="-3.14" upper="3.14" effort="1" velocity="1"/>',
            '<limit effort="1" velocity="1"/>',
            1,
        )
    )
    assert cli_main(["import", str(src), "--output", str(tmp_path / "r.toml")]) == 0
    err = capsys.readouterr().err.splitlines()
    warned = [line for line in err if line.startswith("warning: ")]
    assert len(warned) == 2  # the locked joint, the far DH frame
    assert any("'j1': <limit> has no lower or upper" in line for line in warned)
    suggested = next(line for line in warned if "tol_mm=" in line).split("tol_mm=")[1].split()[0]
    assert cli_main(["import", str(src), "--tol-mm", suggested, "--output", str(tmp_path / "b.toml")]) == 0
    err = capsys.readouterr().err
    assert "DH common normal" not in err
    assert np.abs(snakeik.Robot.load(tmp_path / "b.toml").d).max() < 100.0
    assert cli_main(["import", str(src), "--tol-mm", "1e-12"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mm off the URDF" in err
    assert cli_main(["import", str(src), "--tol-mm", "0"]) == 2
    assert "--tol-mm must be a positive length" in capsys.readouterr().err
