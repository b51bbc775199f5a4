"""Collision detection: the exact capsule test and the paper's Eq. 16, on hand-built cases."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import snakeik
from snakeik.paper.detectors import detector_confusion
from snakeik.safety.collision import (
    CollisionReport,
    check_collisions,
    link_clearance,
    paper_circles,
    paper_poc,
)
from snakeik.safety.obstacles import Spheres

ROBOT = snakeik.preset("paper-4link")
STRAIGHT = np.zeros(4)  # joints on the x axis at 0, 11, 64.12, 75.12, 128.24 mm
RHO = 3.0


def one(center, radius):
    return Spheres([center], [radius], ("liver",))


# ---------------------------------------------------------------- capsule, hand-built
def test_link_through_sphere():
    # sphere centered on link 2 (x from 11 to 64.12): distance 0 -> clearance -(5 + 3)
    c = link_clearance(ROBOT, STRAIGHT, one([40.0, 0.0, 0.0], 5.0), link_radius=RHO)
    assert c.shape == (4, 1)
    # link 1 ends at x = 11: 29 mm away; link 3 starts at 64.12: 24.12 mm; link 4 at 75.12: 35.12
    np.testing.assert_allclose(c[:, 0], [29 - 8, -8, 24.12 - 8, 35.12 - 8], atol=1e-12)
    rep = check_collisions(ROBOT, STRAIGHT, one([40.0, 0.0, 0.0], 5.0), link_radius=RHO)
    assert rep.collides[:, 0].tolist() == [False, True, False, False]
    assert rep.pairs() == [(2, "liver")]
    assert bool(rep.any) and rep.min_clearance_mm == pytest.approx(-8.0, abs=1e-12)


def test_link_tangent_to_sphere_is_a_contact():
    # 8 mm off link 2 = sphere radius 5 + capsule radius 3: touching
    c = link_clearance(ROBOT, STRAIGHT, one([40.0, 8.0, 0.0], 5.0), link_radius=RHO)
    assert c[1, 0] == pytest.approx(0.0, abs=1e-12)
    near = check_collisions(ROBOT, STRAIGHT, one([40.0, 8.0 - 1e-6, 0.0], 5.0), link_radius=RHO)
    far = check_collisions(ROBOT, STRAIGHT, one([40.0, 8.0 + 1e-6, 0.0], 5.0), link_radius=RHO)
    assert bool(near.collides[1, 0]) and not bool(far.collides[1, 0])


def test_link_clear_of_sphere():
    c = link_clearance(ROBOT, STRAIGHT, one([40.0, 20.0, 0.0], 5.0), link_radius=RHO)
    assert c[1, 0] == pytest.approx(12.0, abs=1e-12)
    assert not check_collisions(ROBOT, STRAIGHT, one([40.0, 20.0, 0.0], 5.0), link_radius=RHO).any


def test_beyond_the_tip_uses_the_end_cap():
    # 5 mm beyond the tip along x: distance to link 4 is the end-point distance
    c = link_clearance(ROBOT, STRAIGHT, one([128.24 + 5.0, 0.0, 0.0], 1.0), link_radius=RHO)
    assert c[3, 0] == pytest.approx(5.0 - 1.0 - 3.0, abs=1e-12)


def test_margin_turns_near_misses_into_collisions():
    obstacles = one([40.0, 20.0, 0.0], 5.0)  # clearance 12 mm
    assert not check_collisions(ROBOT, STRAIGHT, obstacles, margin_mm=11.9).any
    assert check_collisions(ROBOT, STRAIGHT, obstacles, margin_mm=12.1).any


# ---------------------------------------------------------------- Eq. 16, hand-built
def test_paper_eq16_on_the_straight_chain():
    obstacles = one([40.0, 20.0, 0.0], 5.0)
    # joint centers 0, 11, 64.12, 75.12 on x; circle radii = link lengths 11, 53.12, 11, 53.12
    d = [math.hypot(40 - x, 20) for x in (0.0, 11.0, 64.12, 75.12)]
    margin = np.array(d) - np.array([11.0, 53.12, 11.0, 53.12]) - 5.0
    rep = check_collisions(ROBOT, STRAIGHT, obstacles, detector="paper")
    np.testing.assert_allclose(rep.clearance_mm[:, 0], margin, atol=1e-12)
    assert rep.collides[:, 0].tolist() == [False, True, False, True]  # the exact test says clear
    assert paper_poc(ROBOT, STRAIGHT, obstacles).tolist() == rep.collides.tolist()


def test_paper_eq16_equality_is_a_collision():
    # link 1 circle: center (0, 0, 0), radius 11; obstacle 16 mm away with radius 5 -> 16 - 11 <= 5
    assert bool(paper_poc(ROBOT, STRAIGHT, one([0.0, 0.0, 16.0], 5.0))[0, 0])
    assert not bool(paper_poc(ROBOT, STRAIGHT, one([0.0, 0.0, 16.001], 5.0))[0, 0])


def test_paper_eq16_link_through_sphere_and_midpoint_reading():
    obstacles = one([40.0, 0.0, 0.0], 5.0)
    assert paper_poc(ROBOT, STRAIGHT, obstacles)[1, 0]
    circ = paper_circles(ROBOT, STRAIGHT, center="midpoint")
    np.testing.assert_allclose(circ.centers[:, 0], [5.5, 37.56, 69.62, 101.68], atol=1e-12)
    np.testing.assert_allclose(circ.radii, [11.0, 53.12, 11.0, 53.12])
    circ = paper_circles(ROBOT, STRAIGHT, center="joint")
    np.testing.assert_allclose(circ.centers[:, 0], [0.0, 11.0, 64.12, 75.12], atol=1e-12)


def test_report_type_and_frozen():
    rep = check_collisions(ROBOT, STRAIGHT, one([40.0, 0.0, 0.0], 5.0))
    assert isinstance(rep, CollisionReport)
    with pytest.raises(AttributeError):
        rep.detector = "paper"


def test_no_obstacles():
    empty = Spheres(np.zeros((0, 3)), np.zeros(0))
    rep = check_collisions(ROBOT, np.zeros((3, 4)), empty)
    assert rep.collides.shape == (3, 4, 0) and not rep.any.any()
    assert np.all(np.isinf(rep.min_clearance_mm))


# ---------------------------------------------------------------- batches and properties
@pytest.mark.parametrize("shape", [(), (5,), (2, 3)])
@pytest.mark.parametrize("detector", ["capsule", "paper"])
def test_batch_equals_loop(shape, detector):
    rng = np.random.default_rng(3)
    q = rng.uniform(-math.pi, math.pi, (*shape, 4))
    obstacles = Spheres(rng.uniform(-60, 60, (3, 3)), [8.0, 12.0, 5.0])
    rep = check_collisions(ROBOT, q, obstacles, detector=detector)
    assert rep.clearance_mm.shape == (*shape, 4, 3) and rep.any.shape == shape
    flat = q.reshape(-1, 4)
    for i, qi in enumerate(flat):
        one_rep = check_collisions(ROBOT, qi, obstacles, detector=detector)
        np.testing.assert_allclose(rep.clearance_mm.reshape(-1, 4, 3)[i], one_rep.clearance_mm, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    q=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
    c=st.lists(st.floats(-130, 130), min_size=3, max_size=3),
    r=st.floats(0.5, 30),
)
def test_capsule_clearance_matches_dense_sampling(q, c, r):
    # independent formulation: sample 2001 points per link and take the nearest
    pts = snakeik.fk_joints(ROBOT, q)
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    dense = [np.min(np.linalg.norm(pts[i] + t * (pts[i + 1] - pts[i]) - c, axis=-1)) for i in range(4)]
    clr = link_clearance(ROBOT, q, ([c], [r]), link_radius=RHO)[:, 0]
    spacing = 53.12 / 2000
    assert np.all(clr <= np.array(dense) - r - RHO + 1e-9)
    assert np.all(clr >= np.array(dense) - r - RHO - spacing / 2 - 1e-9)


@settings(max_examples=40, deadline=None)
@given(
    q=st.lists(st.floats(-math.pi, math.pi), min_size=4, max_size=4),
    c=st.lists(st.floats(-130, 130), min_size=3, max_size=3),
    r=st.floats(0.5, 30),
)
def test_eq16_never_misses_a_zero_radius_link(q, c, r):
    # a ball of radius |link| centered on its joint contains the whole segment
    exact = check_collisions(ROBOT, q, ([c], [r]), link_radius=0.0).collides
    paper = check_collisions(ROBOT, q, ([c], [r]), detector="paper").collides
    assert not np.any(exact & ~paper)


def test_detector_confusion_counts():
    obstacles = one([40.0, 20.0, 0.0], 5.0)  # exact: clear everywhere; Eq. 16: links 2 and 4 flagged
    c = detector_confusion(ROBOT, STRAIGHT[None], obstacles)
    assert c["pairs"]["fp"] == 2 and c["pairs"]["tn"] == 2 and c["pairs"]["tp"] == 0 and c["pairs"]["fn"] == 0
    assert c["pairs"]["false_positive_rate"] == 0.5
    assert c["configurations"]["fp"] == 1 and c["configurations"]["false_positive_rate"] == 1.0


# ---------------------------------------------------------------- bad input
def test_bad_detector_and_options():
    obstacles = one([40.0, 0.0, 0.0], 5.0)
    with pytest.raises(ValueError, match="detector must be one of"):
        check_collisions(ROBOT, STRAIGHT, obstacles, detector="sphere")
    with pytest.raises(ValueError, match="center must be one of"):
        check_collisions(ROBOT, STRAIGHT, obstacles, detector="paper", center="tip")
    with pytest.raises(ValueError, match="link_radius must be finite and >= 0"):
        check_collisions(ROBOT, STRAIGHT, obstacles, link_radius=-1.0)
    with pytest.raises(ValueError, match=r"q must have shape \(\.\.\., 4\)"):
        check_collisions(ROBOT, np.zeros(3), obstacles)
    with pytest.raises(TypeError, match=r"obstacles must be snakeik\.Spheres"):
        check_collisions(ROBOT, STRAIGHT, "liver")


def test_renamed_report_fields_and_deprecated_aliases():
    rep = check_collisions(ROBOT, np.zeros((2, 4)), one([40.0, 0.0, 0.0], 5.0), link_radius=RHO)
    assert rep.clearance_mm.shape == (2, 4, 1)
    np.testing.assert_allclose(rep.min_clearance_mm, [-8.0, -8.0], atol=1e-12)
    with pytest.warns(DeprecationWarning, match="clearance is deprecated, use clearance_mm"):
        assert rep.clearance is rep.clearance_mm
    with pytest.warns(DeprecationWarning, match="min_clearance is deprecated, use min_clearance_mm"):
        np.testing.assert_array_equal(rep.min_clearance, rep.min_clearance_mm)


def test_center_keyword_and_values():
    from snakeik.safety.collision import PAPER_CENTERS

    assert PAPER_CENTERS == ("joint", "midpoint")
    obs = one([40.0, 20.0, 0.0], 5.0)
    joint = check_collisions(ROBOT, STRAIGHT, obs, detector="paper", center="joint")
    mid = check_collisions(ROBOT, STRAIGHT, obs, detector="paper", center="midpoint")
    assert not np.allclose(joint.clearance_mm, mid.clearance_mm)
    with pytest.raises(TypeError):
        check_collisions(ROBOT, STRAIGHT, obs, detector="paper", centre="joint")  # old keyword is gone
