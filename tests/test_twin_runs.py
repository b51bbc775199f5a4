"""Twin runs: a recorded settle, saved as a trajectory CSV + sidecar, played back by the viewer."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import snakeik
from snakeik.cli import main
from snakeik.paper.experiments.fig10 import fig10_experiment, run_file_name, write_runs
from snakeik.sim.runs import TWIN_RUN_KIND, TwinRun, sidecar_path
from snakeik.sim.twin import Twin
from snakeik.viewer.results import load_input
from snakeik.viewer.session import ViewerSession

Q_CMD = np.array([0.3, -0.5, 0.8, 0.2])
PHASE = np.array([0.3, -0.5, 0.1, 0.9])


@pytest.fixture(scope="module")
def twin() -> Twin:
    return Twin(snakeik.preset("paper-4link"))


@pytest.fixture(scope="module")
def settled(twin: Twin):
    kw = {"q_start": Q_CMD + 0.008, "backlash_phase": PHASE, "duration_s": 0.8}
    plain = twin.settle(Q_CMD, **kw)
    recorded = twin.settle(Q_CMD, record_every_s=5e-3, run_meta={"label": "test"}, **kw)
    return plain, recorded


@pytest.fixture(scope="module")
def fig10_runs(tmp_path_factory: pytest.TempPathFactory):
    out = tmp_path_factory.mktemp("fig10_runs")
    args = [
        "experiment",
        "fig10",
        "--trials",
        "2",
        "--seed",
        "0",
        "--no-figure",
        "--no-progress",
        "--save-runs",
    ]
    code = main([*args, "--out", str(out)])
    assert code == 0
    return out


def test_recording_reads_the_state_without_changing_the_simulation(settled) -> None:
    plain, recorded = settled
    assert plain.run is None
    run = recorded.run
    assert isinstance(run, TwinRun)
    assert np.array_equal(plain.tip_mm, recorded.tip_mm) and np.array_equal(plain.q_link, recorded.q_link)
    # a sample at 0, every 5 ms (5 control periods), the last at the end of the settle
    assert run.t[0] == 0.0 and len(run.t) == 161
    np.testing.assert_allclose(np.diff(run.t), 5e-3, rtol=1e-9)
    assert abs(run.t[-1] - recorded.time_s) < 1e-12
    assert np.array_equal(run.q_start, Q_CMD + 0.008) and np.array_equal(run.backlash_phase, PHASE)
    assert run.columns() == [
        "t",
        *(f"{p}{i}" for p in ("q", "qd", "qdd") for i in range(1, 5)),
        "x",
        "y",
        "z",
    ]


def test_last_sample_is_the_settled_state_and_tips_are_the_mujoco_site(settled) -> None:
    _, recorded = settled
    run = recorded.run
    assert np.array_equal(run.settled_tip_mm, recorded.tip_mm)
    assert np.array_equal(run.settled_q, recorded.q_link)
    robot = snakeik.preset("paper-4link")
    # every sample's tip is the MuJoCo site, which is fk of the link angles (gear + backlash)
    assert np.abs(snakeik.fk(robot, run.q) - run.tip).max() < 1e-9
    mech = np.linalg.norm(recorded.tip_mm - snakeik.fk(robot, Q_CMD))
    assert abs(run.settle_error_mm - mech) < 1e-12 and 0.0 < mech < 5.0
    # the drive moved: the start is away from the end, and it came to rest
    assert np.linalg.norm(run.tip[0] - run.tip[-1]) > 0.1 and np.abs(run.qd[-1]).max() < 1e-2


def test_csv_round_trip_in_the_timed_trajectory_format(settled, tmp_path: Path) -> None:
    run = settled[1].run
    csv_path, side = run.to_csv(tmp_path / "run.csv")
    assert side == tmp_path / "run.json" and side == sidecar_path(csv_path)
    header = csv_path.read_text().splitlines()[0].split(",")
    assert header == run.columns()
    meta = json.loads(side.read_text())
    assert meta["kind"] == TWIN_RUN_KIND and meta["robot"] == "paper-4link" and meta["csv"] == "run.csv"
    assert meta["q_cmd"] == Q_CMD.tolist() and meta["settle_error_mm"] == run.settle_error_mm
    back = TwinRun.from_csv(csv_path)
    for name in ("t", "q", "qd", "qdd", "tip", "q_cmd", "q_start", "backlash_phase"):
        assert np.array_equal(getattr(back, name), getattr(run, name)), name
    assert back.robot == run.robot and back.robot_model == run.robot_model and back.meta == {"label": "test"}


@given(
    T=st.integers(1, 6),
    n=st.integers(1, 5),
    data=st.data(),
)
def test_fuzz_round_trip(
    T: int, n: int, data: st.DataObject, tmp_path_factory: pytest.TempPathFactory
) -> None:
    finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
    t = np.cumsum(data.draw(arrays(float, T, elements=st.floats(1e-6, 10.0))))
    run = TwinRun(
        robot="custom",
        t=t - t[0],
        q=data.draw(arrays(float, (T, n), elements=finite)),
        qd=data.draw(arrays(float, (T, n), elements=finite)),
        qdd=data.draw(arrays(float, (T, n), elements=finite)),
        tip=data.draw(arrays(float, (T, 3), elements=finite)),
        q_cmd=np.zeros(n),
        q_start=np.ones(n),
        backlash_phase=np.full(n, -0.5),
    )
    path = tmp_path_factory.mktemp("fuzz") / "r.csv"
    _, side = run.to_csv(path)
    back = TwinRun.from_csv(path)
    assert np.array_equal(back.table(), run.table()) and back.n == n
    # no robot model: no commanded tip, and the sidecar stays strict JSON (null, not NaN)
    assert json.loads(side.read_text())["settle_error_mm"] is None


def test_viewer_plays_a_twin_run_to_the_settled_angles(settled, tmp_path: Path) -> None:
    _, recorded = settled
    run = recorded.run
    csv_path, side = run.to_csv(tmp_path / "run.csv")
    for arg in (csv_path, side):  # the CSV and its sidecar both open the run
        vi = load_input(arg)
        assert vi.robot.name == "paper-4link" and vi.playback is not None
        assert vi.playback.kind == "trajectory" and vi.playback.label == "twin run run.csv"
        assert len(vi.lines) == 1 and np.array_equal(vi.lines[0][-1], run.tip[-1])  # tip trace
        s = ViewerSession.from_input(vi)
        assert abs(s.playback.duration - 0.8) < 1e-9
        end = s.playback_at(1e9)  # clamped to the last sample
        assert np.array_equal(end.q, recorded.q_link)
        assert np.linalg.norm(end.tip - recorded.tip_mm) < 1e-9
        start = s.playback_at(0.0)
        assert np.array_equal(start.q, run.q[0])
    # --robot still wins over the sidecar (it must have as many joints)
    with pytest.raises(ValueError, match="2 joints"):
        load_input(csv_path, robot=snakeik.preset("paper-2link"))


def test_fig10_save_runs_writes_the_first_trial_of_each_posture(fig10_runs: Path) -> None:
    labels = ("default", "row 13", "row 14", "row 15")
    names = [run_file_name(label) for label in labels]
    assert names == ["run_default.csv", "run_row_13.csv", "run_row_14.csv", "run_row_15.csv"]
    res = fig10_experiment(trials=2, seed=0, show_progress=False, record_runs=True)
    plain = fig10_experiment(trials=2, seed=0, show_progress=False)
    assert plain.budget.runs == () and np.array_equal(plain.budget.simulated, res.budget.simulated)
    for i, name in enumerate(names):
        run = TwinRun.from_csv(fig10_runs / name)
        assert run.meta["label"] == labels[i] and run.meta["trial"] == 0
        # the saved run is the budget's first trial: its last tip is that trial's simulated tip
        assert np.array_equal(run.tip[-1], res.budget.simulated[i, 0])
        assert np.array_equal(run.q_cmd, res.budget.q_ik[i])
        end = ViewerSession.from_input(load_input(fig10_runs / name)).playback_at(1e9)
        assert np.linalg.norm(end.tip - res.budget.simulated[i, 0]) < 1e-9
    with pytest.raises(ValueError, match="record_runs=True"):
        write_runs(plain, fig10_runs / "none")


def test_bad_files_give_one_line_errors(
    twin: Twin, settled, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run = settled[1].run
    csv_path, side = run.to_csv(tmp_path / "run.csv")
    lone = tmp_path / "lone.csv"
    lone.write_text(csv_path.read_text())
    with pytest.raises(ValueError, match="no twin-run sidecar"):
        TwinRun.from_csv(lone)
    broken = tmp_path / "broken.csv"
    broken.write_text(csv_path.read_text().replace("0.0,", "zero,", 1))
    (tmp_path / "broken.json").write_text(side.read_text())
    with pytest.raises(ValueError, match="not a number"):
        TwinRun.from_csv(broken)
    with pytest.raises(ValueError, match="not a number"):
        load_input(broken)
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("t,q1,x,y,z\n0,1,2,3,4\n")
    (tmp_path / "wrong.json").write_text(side.read_text())
    with pytest.raises(ValueError, match="expected the header"):
        TwinRun.from_csv(wrong)
    orphan = tmp_path / "orphan.json"
    orphan.write_text(json.dumps({"kind": TWIN_RUN_KIND, "csv": "gone.csv", "robot": "paper-4link"}))
    with pytest.raises(ValueError, match=r"gone\.csv is not next to it"):
        load_input(orphan)
    half = tmp_path / "half.json"
    half.write_text(json.dumps({"kind": TWIN_RUN_KIND}))
    with pytest.raises(ValueError, match="'csv' and 'robot'"):
        load_input(half)
    with pytest.raises(ValueError, match=r"must end in \.csv"):
        run.to_csv(tmp_path / "run.txt")
    with pytest.raises(ValueError, match="q_cmd must have shape"):
        TwinRun("x", [0.0], [[0.0]], [[0.0]], [[0.0]], [[0.0, 0.0, 0.0]], [0.0, 1.0], [0.0], [0.0])
    with pytest.raises(ValueError, match="record_every_s"):
        twin.settle(Q_CMD, record_every_s=0.0)
    # the CLI: exit 2 and one line on stderr
    capsys.readouterr()
    assert main(["view", str(orphan), "--no-browser"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "gone.csv" in err
