"""The paper method against an independent re-implementation written from the paper."""

import sys
from pathlib import Path

import numpy as np
import pytest

import snakeik
from snakeik.paper.printed_tables import table3
from snakeik.paper.workspace import paper_workspace, subsample_indices

sys.path.insert(0, str(Path(__file__).parent))
import independent_vpik as vpik


@pytest.fixture(scope="module")
def subsample():
    robot = snakeik.preset("paper-4link")
    _, targets = paper_workspace(robot)
    return robot, targets[subsample_indices(len(targets), 2000)]


@pytest.mark.parametrize("vp_m, independent", [("eq8-9", "eq89"), ("eq5-7", "eq57")])
def test_same_errors_on_workspace_subsample(subsample, vp_m, independent):
    robot, tp = subsample
    ours = snakeik.solve(robot, tp, method="paper", vp_m=vp_m)
    q = vpik.solve(tp, vpm=independent)
    err = vpik.nrm(vpik.tip(q) - tp)
    assert np.allclose(ours.error_mm, err, atol=1e-9, rtol=0)


def test_independent_fk_matches_snakeik():
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, (50, 4))
    assert np.allclose(vpik.tip(q), snakeik.fk(snakeik.preset("paper-4link"), q), atol=1e-12)


def test_same_angles_on_table3_four_link_rows():
    t = table3()
    rows = t["module_links"] == 4
    tp = t["target"][rows]
    ours = snakeik.solve(snakeik.preset("paper-4link"), tp, method="paper")
    theirs = vpik.solve(tp)
    d = (ours.q - theirs + np.pi) % (2 * np.pi) - np.pi
    assert np.abs(d).max() < 1e-9
