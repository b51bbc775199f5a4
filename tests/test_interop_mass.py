"""The documented mass model (issue #12): what URDF/MJCF inertials and snakeik.dynamics read."""

from __future__ import annotations

import math

import numpy as np
import pytest

import snakeik
from snakeik import Robot
from snakeik.model.mass import LinkInertials, MassModel, link_inertials
from snakeik.model.tolerances import LINK_RADIUS_MM


def _sampled_inertials(
    robot: Robot, mass: MassModel, i: int, n_pts: int = 400_000
) -> tuple[float, np.ndarray, np.ndarray]:
    """Monte-Carlo mass, COM and inertia of link ``i`` (tube + cap sphere), an independent check."""
    rng = np.random.default_rng(i)
    a, d, al = robot.a[i], robot.d[i], robot.alpha[i]
    start = np.array([-a, -d * math.sin(al), -d * math.cos(al)])
    length = float(np.linalg.norm(start))
    u = -start / length
    ro, ri = mass.tube_outer_radius_mm, mass.tube_outer_radius_mm - mass.tube_wall_mm
    # tube: uniform in the annulus x length
    rad = np.sqrt(rng.uniform(ri * ri, ro * ro, n_pts))
    phi = rng.uniform(0, 2 * math.pi, n_pts)
    h = rng.uniform(0, length, n_pts)
    e1 = np.cross(u, [0.0, 0.0, 1.0] if abs(u[2]) < 0.9 else [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(u, e1)
    tube = start + h[:, None] * u + rad[:, None] * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
    m_tube = mass.tube_kg_per_mm * length
    # cap: uniform in the ball at the origin
    v = rng.normal(size=(n_pts, 3))
    v *= (mass.actuator_radius_mm * rng.uniform(0, 1, n_pts) ** (1 / 3) / np.linalg.norm(v, axis=1))[:, None]
    m_cap = mass.tip_kg if i == robot.n - 1 else mass.actuator_kg
    pts = np.concatenate([tube, v])
    w = np.concatenate([np.full(n_pts, m_tube / n_pts), np.full(n_pts, m_cap / n_pts)])
    total = w.sum()
    com = (w[:, None] * pts).sum(axis=0) / total
    r = pts - com
    inertia = np.einsum(
        "k,kij->ij", w, (r * r).sum(axis=1)[:, None, None] * np.eye(3) - r[:, :, None] * r[:, None, :]
    )
    return float(total), com, inertia


def test_defaults_are_documented_values() -> None:
    m = MassModel()
    assert m.tube_outer_radius_mm == LINK_RADIUS_MM
    assert (m.tube_wall_mm, m.tube_density_kg_m3, m.actuator_kg, m.tip_kg, m.carriage_kg) == (
        0.5,
        2700.0,
        0.008,
        0.002,
        0.150,
    )
    # aluminium tube, 6 mm OD x 0.5 mm wall: pi (3^2 - 2.5^2) mm^2 x 2700 kg/m^3
    assert m.tube_kg_per_mm == pytest.approx(math.pi * 2.75 * 2700e-9, rel=1e-15)


def test_shapes_and_frames() -> None:
    robot = snakeik.preset("paper-4link")
    li = link_inertials(robot)
    assert isinstance(li, LinkInertials)
    assert li.mass_kg.shape == (4,) and li.com_mm.shape == (4, 3) and li.inertia_kg_mm2.shape == (4, 3, 3)
    # paper links lie along -x of their own DH frame (O_{i-1} at (-a, 0, 0)): COM on that segment
    assert np.all(li.com_mm[:, 0] <= 0) and np.all(li.com_mm[:, 0] >= -robot.a)
    assert np.allclose(li.com_mm[:, 1:], 0.0)
    assert li.total_kg == pytest.approx(li.mass_kg.sum() + 0.15)
    assert not li.mass_kg.flags.writeable


@pytest.mark.parametrize("i", [0, 1, 2])
def test_matches_monte_carlo(i: int) -> None:
    robot = Robot(a=[11.0, 30.0, 0.0], alpha=[-1.2, 0.4, 2.0], d=[7.0, -12.0, 20.0])
    mass = MassModel(tube_wall_mm=1.0, actuator_kg=0.01, tip_kg=0.004)
    li = link_inertials(robot, mass)
    m, com, inertia = _sampled_inertials(robot, mass, i)
    assert li.mass_kg[i] == pytest.approx(m, rel=1e-12)
    assert np.abs(li.com_mm[i] - com).max() < 0.05  # mm, sampling noise
    assert np.abs(li.inertia_kg_mm2[i] - inertia).max() < 0.01 * np.abs(inertia).max()


@pytest.mark.parametrize("robot", [snakeik.preset("snake-6module"), Robot(a=[0.0, 0.0], alpha=[0.0, 1.0])])
def test_inertia_is_physical(robot: Robot) -> None:
    li = link_inertials(robot)
    for inertia in li.inertia_kg_mm2:
        assert np.allclose(inertia, inertia.T, rtol=0, atol=1e-18)
        ev = np.linalg.eigvalsh(inertia)
        assert ev.min() > 0
        assert ev[0] + ev[1] >= ev[2] * (1 - 1e-12)  # triangle inequality (MuJoCo checks it)


def test_zero_length_link_has_only_its_cap() -> None:
    li = link_inertials(Robot(a=[10.0, 0.0], alpha=[0.0, 0.0]))
    assert li.mass_kg[1] == 0.002 and np.array_equal(li.com_mm[1], np.zeros(3))
    assert np.allclose(li.inertia_kg_mm2[1], np.eye(3) * 0.4 * 0.002 * 9.0)


def test_from_dict_and_errors() -> None:
    assert MassModel.from_dict({"actuator_kg": 0.02}).actuator_kg == 0.02
    assert MassModel.from_dict(MassModel().to_dict()) == MassModel()
    with pytest.raises(ValueError, match="unknown mass model keys"):
        MassModel.from_dict({"motor_kg": 1})
    with pytest.raises(ValueError, match="tube_wall_mm"):
        MassModel(tube_wall_mm=4.0)
    with pytest.raises(ValueError, match="actuator_kg"):
        MassModel(actuator_kg=-1.0)
    with pytest.raises(ValueError, match="tube_density_kg_m3"):
        MassModel(tube_density_kg_m3=math.nan)
    with pytest.raises(TypeError, match="tip_kg"):
        MassModel(tip_kg="1")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="robot"):
        link_inertials("paper-4link")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="mass"):
        link_inertials(snakeik.preset("paper-2link"), {"tip_kg": 1})  # type: ignore[arg-type]
