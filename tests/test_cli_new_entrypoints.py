"""Regressions from the bad-input review of the issue #12-#15 subcommands and entry points.

Each test pins one defect found by trying the new commands as a demanding user would: the CLI
must answer bad input with exit 2 and one ``error:`` line (never a traceback), an unreachable
target is a result, and ``python -W error`` stays clean.
"""

from __future__ import annotations

import io
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from snakeik.cli import build_parser, main
from snakeik.model.presets import preset

_NUMPY_CPU_NAMES = "ignore:During parsing environment variable:ImportWarning"


def _error_line(capsys: pytest.CaptureFixture[str], code: int, command: str) -> str:
    err = capsys.readouterr().err
    assert code == 2, err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith(f"snakeik {command}: error: ")
    assert "Traceback" not in err
    return lines[0]


@pytest.mark.parametrize(
    ("flag", "value"),
    [("--vmax", "1e-300"), ("--amax", "1e-300"), ("--jmax", "1e-300"), ("--vmax", "1e300")],
)
def test_plan_absurd_limits_are_refused(capsys: pytest.CaptureFixture[str], flag: str, value: str) -> None:
    # before: --amax 1e-300 gave a ruckig traceback, --vmax 1e-300 a "0 s" trajectory (exit 0)
    code = main(["plan", "paper_fig9", "--goal", "0.1", "0.2", "0.3", "0.4", flag, value])
    line = _error_line(capsys, code, "plan")
    assert flag.lstrip("-") in line and "must lie in" in line


def test_path_timed_tiny_acceleration_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["path", "paper_fig9", "--timed", "--amax", "1e-300"])
    assert "amax" in _error_line(capsys, code, "path")


def test_joint_limits_range_in_library() -> None:
    from snakeik.motion.timing import LIMIT_RANGE, JointLimits, resolve_limits

    with pytest.raises(ValueError, match="velocity limits must lie in"):
        JointLimits.uniform(4, LIMIT_RANGE[0] / 10, 1.0)
    with pytest.raises(ValueError, match="acceleration limits must lie in"):
        JointLimits.uniform(4, 1.0, LIMIT_RANGE[1] * 10)
    with pytest.raises(ValueError, match="vmax must lie in"):
        resolve_limits(4, None, vmax=1e-300)
    assert resolve_limits(4, None, vmax=LIMIT_RANGE[0]).velocity.tolist() == [LIMIT_RANGE[0]] * 4


def _parse_limits(argv: list[str]) -> object:
    from snakeik.cli._timing import limits_from

    args = build_parser().parse_args(["plan", "paper_fig9", "--goal", "0", "0", "0", "0", *argv])
    return limits_from(args, 4)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    flag=st.sampled_from(["--vmax", "--amax", "--jmax"]),
    values=st.lists(
        st.one_of(
            st.floats(allow_nan=False, allow_infinity=False, width=64),
            st.sampled_from([0.0, -1.0, 1e-300, 1e-7, 1e-6, 1e9, 1e10, 1e300]),
        ),
        min_size=1,
        max_size=6,
    ),
)
def test_fuzz_limit_options(flag: str, values: list[float]) -> None:
    """Any list of finite numbers: JointLimits within LIMIT_RANGE, or a ValueError naming the flag."""
    from snakeik.motion.timing import LIMIT_RANGE, JointLimits

    try:
        lim = _parse_limits([flag, *(repr(v) for v in values)])
    except ValueError as exc:
        assert flag.lstrip("-") in str(exc)
        assert "\n" not in str(exc)
        return
    except SystemExit:  # argparse refused a numeral it does not accept (e.g. "1e+300" is fine, "inf" not)
        return
    assert isinstance(lim, JointLimits)
    assert len(values) in (1, 4)
    for arr in (lim.velocity, lim.acceleration, lim.jerk):
        if arr is not None:
            assert np.all((arr >= LIMIT_RANGE[0]) & (arr <= LIMIT_RANGE[1]))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(lines=st.lists(st.text(alphabet="0123456789.,-+eE xnaif\t", max_size=20), max_size=4))
def test_fuzz_teleop_stdin(lines: list[str]) -> None:
    """Any stdin: exit 0 (one command row per target) or exit 2 with one error line, no traceback."""
    out, err = io.StringIO(), io.StringIO()
    old = sys.stdin, sys.stdout, sys.stderr
    sys.stdin, sys.stdout, sys.stderr = io.StringIO("\n".join(lines) + "\n"), out, err
    try:
        code = main(["teleop"])
    finally:
        sys.stdin, sys.stdout, sys.stderr = old
    assert code in (0, 2)
    if code == 2:
        assert len(err.getvalue().strip().splitlines()) == 1
        assert err.getvalue().startswith("snakeik teleop: error: stdin line")


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--scene", "nosuch"], "--scene applies only"),
        (["--robot", "paper-2link"], "--robot applies only"),
        (["--save-dir", "FILE"], "--save-dir"),
        (["--state-file", "DIR"], "--state-file"),
        (["--state-file", "DIR/missing/state.json"], "does not exist"),
    ],
)
def test_view_checks_options_before_serving(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, extra: list[str], needle: str
) -> None:
    # before: these were ignored (or failed later, inside the running server) and the viewer served
    (tmp_path / "file.txt").write_text("x")
    extra = [e.replace("FILE", str(tmp_path / "file.txt")).replace("DIR", str(tmp_path)) for e in extra]
    code = main(["view", "paper_fig9", "--no-browser", "--port", "0", *extra])
    assert needle in _error_line(capsys, code, "view")


def test_view_unusable_host_names_the_option(capsys: pytest.CaptureFixture[str]) -> None:
    # 192.0.2.1 (TEST-NET-1) is on no interface of this machine: bind fails at once
    code = main(["view", "paper_fig9", "--no-browser", "--port", "0", "--host", "192.0.2.1"])
    err = capsys.readouterr().err
    assert code == 2
    last = err.strip().splitlines()[-1]  # the line before it is the documented no-authentication warning
    assert last.startswith("snakeik view: error: cannot serve on --host '192.0.2.1'")
    assert "Traceback" not in err


_NO_ORGANS = """obstacles = []
name = "far"
robot = "paper-4link"
[path]
type = "points"
points = [[500.0, 0.0, 0.0], [600.0, 0.0, 0.0]]
"""


@pytest.mark.parametrize("timed", [False, True])
def test_path_json_without_organs(capsys: pytest.CaptureFixture[str], tmp_path: Path, timed: bool) -> None:
    # before: exit 2 "the result holds a non-finite number" (the clearance to no organ is inf)
    scene = tmp_path / "far.toml"
    scene.write_text(_NO_ORGANS)
    code = main(["path", str(scene), "--json", *(["--timed"] if timed else [])])
    out = capsys.readouterr().out
    assert code == 1  # unreachable targets: a result, exit 1
    doc = json.loads(out)
    assert doc["unreachable"] == [0, 1]
    assert doc["min_clearance_mm"] == [None, None]
    if timed:
        assert doc["trajectory"]["method"] == "toppra"


def test_json_nulls() -> None:
    from snakeik.cli._timing import json_nulls

    assert json_nulls({"a": [1.0, float("inf"), np.float64("nan")], "b": (np.array([2.0, -np.inf]),)}) == {
        "a": [1.0, None, None],
        "b": [[2.0, None]],
    }


def test_torques_path_uses_the_given_robot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    # before: the --path part silently used the scene's robot (paper-4link) for any ROBOT
    code = main(["torques", "paper-2link", "--path", "paper_fig9", "--out", str(tmp_path), "--no-plot"])
    out = capsys.readouterr().out
    assert code == 0
    header = (tmp_path / "path_torques.csv").read_text().splitlines()[0].split(",")
    assert [c for c in header if c.startswith("q")] == ["q1", "q2"]
    assert "10 unreachable" in out


def test_inverse_dynamics_overflow_and_broadcast() -> None:
    from snakeik.dynamics import gravity_torques, inverse_dynamics

    r = preset("paper-4link")
    with pytest.raises(ValueError, match="qd, qdd and gravity_mm_s2 too large"):
        inverse_dynamics(r, np.zeros(4), np.full(4, 1e200), np.zeros(4))
    with pytest.raises(ValueError, match="q, qd and qdd must broadcast"):
        inverse_dynamics(r, np.zeros((5, 4)), np.zeros(4), np.zeros((2, 4)))
    # huge gravity stays finite here (small levers); -W error must not see a warning either way
    assert np.all(np.isfinite(gravity_torques(r, np.full(4, 0.3), gravity_mm_s2=(1e300, 1e300, 1e300))))


def test_from_urdf_empty_source() -> None:
    from snakeik.model import from_urdf

    with pytest.raises(ValueError, match="source is empty"):
        from_urdf("  ")


def test_twin_settle_refuses_endless_duration() -> None:
    from snakeik.sim.twin import MAX_SETTLE_STEPS, Twin

    twin = Twin(preset("paper-2link"))
    with pytest.raises(ValueError, match="MAX_SETTLE_STEPS"):
        twin.settle(np.zeros(2), duration_s=1e9)
    assert MAX_SETTLE_STEPS >= 1000  # a few simulated seconds always fit


def test_ruckig_refusal_is_a_value_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import snakeik.motion.timing as timing

    monkeypatch.setattr(timing, "LIMIT_RANGE", (1e-320, 1e300))  # let an absurd limit through
    lim = timing.JointLimits.uniform(4, 1.0, 1e-300, 1e-297)
    with pytest.raises(ValueError, match="ruckig cannot time segment 0"):
        timing.time_parametrize(
            preset("paper-4link"), np.array([[0.0] * 4, [0.1, 0.2, 0.3, 0.4]]), limits=lim
        )


def test_new_subcommands_bad_input_under_w_error(tmp_path: Path) -> None:
    """A few bad inputs through the real interpreter with ``-W error``: exit 2, one line."""
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot")
    for argv in (
        ["import", str(bad)],
        ["plan", "paper_fig9", "--goal", "0.1", "0.2", "0.3", "0.4", "--amax", "1e-300"],
        ["export", "paper-4link", "-o", str(tmp_path)],
    ):
        # warnings are errors, except numpy's own about a NPY_DISABLE_CPU_FEATURES name it does not
        # dispatch on (a setting of the test run; see docs/reliability.md), raised at numpy's import
        p = subprocess.run(
            [sys.executable, "-W", "error", "-W", _NUMPY_CPU_NAMES, "-m", "snakeik", *argv],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert p.returncode == 2, (argv, p.stderr)
        assert len(p.stderr.strip().splitlines()) == 1, (argv, p.stderr)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (
            ["plan", "paper_fig9", "--goal", "0.1", "0.2", "0.3", "0.4", "--timing", "toppra", "--jmax", "5"],
            "--jmax",
        ),
        (["path", "paper_fig9", "--timed", "--jmax", "5", "--blend-tol", "1"], "--blend-tol"),
    ],
)
def test_contradictory_timing_flags(capsys: pytest.CaptureFixture[str], argv: list[str], needle: str) -> None:
    # before: the jerk limit (toppra) or the blend tolerance (ruckig) was silently ignored
    assert needle in _error_line(capsys, main(argv), argv[0])


def test_follow_animate_into_directory(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    # before: one error line, then matplotlib's "Animation was deleted" UserWarning on stderr
    code = main(["follow", "lumen_demo", "--animate", str(tmp_path)])
    assert "--animate" in _error_line(capsys, code, "follow")


@pytest.mark.parametrize("robot", ["snake-3module", "snake-4module"])
def test_torques_path_on_2n_link_modules(
    robot: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    # issue #23 item 4: --path with avoidance takes 6- and 8-link modules (the exact 2n-link solver's members
    # as the candidates); it raised the 2/4-link model's ValueError before
    code = main(["torques", robot, "--path", "paper_fig9", "--out", str(tmp_path), "--no-plot"])
    out = capsys.readouterr().out
    assert code == 0
    n = preset(robot).n
    rows = (tmp_path / "path_torques.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert [c for c in header if c.startswith("q")] == [f"q{i + 1}" for i in range(n)]
    assert len(rows) > 10 and "path paper_fig9" in out
