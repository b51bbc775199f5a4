"""Full-size checks (SNAKEIK_SLOW=1): all 194,481 targets of each paper workspace to 1e-6 mm."""

import numpy as np
import pytest

import snakeik
from snakeik import Status
from snakeik.paper.workspace import paper_workspace


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-2link", "paper-4link"])
def test_full_workspace(name):
    robot = snakeik.preset(name)
    _, targets = paper_workspace(robot)
    assert len(targets) == 194_481
    res = snakeik.solve(robot, targets)
    err = np.linalg.norm(snakeik.fk(robot, res.q) - targets, axis=-1)
    print(f"{name}: {np.count_nonzero(err <= 1e-6)}/{len(err)} within 1e-6 mm, max {err.max():.3g} mm")
    assert np.count_nonzero(err <= 1e-6) == 194_481
    assert np.all(res.status == Status.REACHED)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-2link", "paper-4link"])
def test_many_random_configurations(name):
    robot = snakeik.preset(name)
    q = np.random.default_rng(99).uniform(-np.pi, np.pi, (200_000, robot.n))
    targets = snakeik.fk(robot, q)
    res = snakeik.solve(robot, targets)
    err = np.linalg.norm(snakeik.fk(robot, res.q) - targets, axis=-1)
    assert np.all(err <= 1e-6), f"{np.count_nonzero(err > 1e-6)} misses, max {err.max()}"
