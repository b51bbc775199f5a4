"""Fig. 10 on the twin: the error budget adds up, each source switched off alone, CLI and reproduce."""

from __future__ import annotations

import numpy as np
import pytest

import snakeik
from snakeik.cli import main
from snakeik.paper.experiments.fig10 import (
    ABLATIONS,
    FIG10_ROWS,
    fig10_experiment,
    fig10_postures,
    run_ablation,
)
from snakeik.sim.budget import TERMS

TRIALS = 4


@pytest.fixture(scope="module")
def ablation():
    return run_ablation(method="paper", trials=TRIALS, seed=3, show_progress=False)


def _mean(res, term):
    return float(np.linalg.norm(res.budget.errors[term], axis=-1).mean())


def test_postures_are_the_default_and_the_last_three_table2_targets():
    labels, targets, q = fig10_postures("paper")
    t2 = snakeik.paper.printed_tables.table2()
    assert FIG10_ROWS == (13, 14, 15) == tuple(int(i) for i in t2["id"][-3:])
    assert np.array_equal(targets[1:], t2["target"][-3:])
    assert np.array_equal(q[0], np.zeros(4)) and np.allclose(
        targets[0], snakeik.fk(snakeik.preset("paper-4link"), q[0])
    )
    assert labels == ("default", "row 13", "row 14", "row 15")
    _, t_exact, q_exact = fig10_postures("exact")
    assert np.linalg.norm(snakeik.fk(snakeik.preset("paper-4link"), q_exact) - t_exact, axis=-1).max() < 1e-6


def test_terms_add_up_to_the_total_exactly(ablation):
    b = ablation["all sources"].budget
    total = sum(b.errors[k] for k in TERMS)
    assert np.abs(total - b.total).max() < 1e-9
    assert b.simulated.shape == b.measured.shape == (4, TRIALS, 3)


def test_each_source_switched_off_alone(ablation):
    full = ablation["all sources"]
    # the IK term is the same whatever the mechanism or the tracker do
    for res in ablation.values():
        assert np.array_equal(res.budget.errors["ik"], full.budget.errors["ik"])
    # backlash dominates the mechanism: without it the mechanism term falls by > 10x
    assert _mean(full, "mechanism") > 0.3
    assert _mean(ablation["no backlash"], "mechanism") < 0.1 * _mean(full, "mechanism")
    # quantisation (1.2 µrad at the output) is invisible next to 0.5 deg of backlash
    assert 0.9 < _mean(ablation["no quantisation"], "mechanism") / _mean(full, "mechanism") < 1.1
    # without gravity nothing loads the backlash: each link stays at its random phase inside
    # it instead of lying on a flank, so the mechanism term drops but does not vanish
    assert 0.2 < _mean(ablation["no gravity"], "mechanism") / _mean(full, "mechanism") < 0.9
    # with backlash, quantisation and gravity all off, the twin lands on fk(q_IK)
    assert _mean(ablation["ideal mechanism"], "mechanism") < 1e-3
    # no tracker noise: the tracker term vanishes (to rounding of the 1.5 m transforms)
    assert _mean(ablation["no tracker noise"], "tracker") < 1e-9
    assert _mean(ablation["no tracker noise"], "registration") > 0.02
    # no fiducial noise: the registration is exact
    assert _mean(ablation["no registration noise"], "registration") < 1e-9
    assert _mean(ablation["no registration noise"], "tracker") > 0.1
    # switching a tracker source off leaves the mechanism exactly as it was (same seed)
    assert np.array_equal(ablation["no tracker noise"].budget.simulated, full.budget.simulated)
    assert set(ablation) == set(ABLATIONS)


def test_no_backlash_leaves_gravity_sag_and_quantisation():
    from snakeik.sim.budget import ErrorSources

    sag = fig10_experiment(
        trials=2, seed=0, sources=ErrorSources(backlash=False, quantisation=False), show_progress=False
    )
    quant = fig10_experiment(
        trials=2, seed=0, sources=ErrorSources(backlash=False, gravity=False), show_progress=False
    )
    m_sag, m_quant = _mean(sag, "mechanism"), _mean(quant, "mechanism")
    assert 1e-3 < m_sag < 0.05  # tau / K at ~0.01 N·m over 312.5 N·m/rad, times ~100 mm
    assert 0 < m_quant < 1e-3  # 1.2 µrad steps at the output


def test_same_seed_same_numbers():
    a = fig10_experiment(trials=2, seed=11, show_progress=False)
    b = fig10_experiment(trials=2, seed=11, show_progress=False)
    assert np.array_equal(a.budget.measured, b.budget.measured)


def test_experiment_and_reproduce_share_one_seed(tmp_path, capsys):
    # the README's Fig. 10 numbers come from docs/results (reproduce); `snakeik experiment fig10`
    # without --seed must give the same draws, so both default to the reproduction's seed
    from snakeik.paper.experiments.fig10 import DEFAULT_SEED, DEFAULT_TRIALS
    from snakeik.paper.reproduce.context import Settings
    from snakeik.paper.reproduce.exp_fig10 import FULL_TRIALS

    assert DEFAULT_SEED == Settings(out=tmp_path).seed == snakeik.paper.workspace.QUICK_SEED
    assert FULL_TRIALS == DEFAULT_TRIALS
    assert fig10_experiment(trials=1, show_progress=False).budget.seed == DEFAULT_SEED
    out = tmp_path / "f10"
    argv = ["experiment", "fig10", "--trials", "1", "--no-figure", "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    assert f"1 trials, seed {DEFAULT_SEED})" in (out / "fig10_budget.md").read_text()


def test_cli_experiment_fig10_writes_tables_and_figure(tmp_path, capsys):
    out = tmp_path / "f10"
    assert (
        main(["experiment", "fig10", "--trials", "3", "--seed", "1", "--out", str(out), "--no-progress"]) == 0
    )
    text = capsys.readouterr().out
    assert "error budget per posture" in text and "Monte Carlo: 3 trials x 4 postures" in text
    for name in (
        "fig10_points.md",
        "fig10_points.csv",
        "fig10_budget.md",
        "fig10_budget.csv",
        "fig10_twin.png",
    ):
        assert (out / name).stat().st_size > 0
    budget = (out / "fig10_budget.csv").read_text()
    assert budget.count("\n") == 1 + 4 * 6  # header + 4 postures x (4 terms + offset + total)


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["experiment", "fig10", "--trials", "0", "--out", "x"], "--trials"),
        (["experiment", "fig10", "--method", "dls", "--out", "x"], "invalid choice"),
        (["experiment", "fig11", "--out", "x"], "invalid choice"),
    ],
)
def test_cli_experiment_bad_arguments(argv, match, capsys):
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert match in capsys.readouterr().err


def test_cli_torques_map_and_path(tmp_path, capsys):
    out = tmp_path / "tq"
    assert (
        main(["torques", "paper-4link", "--per-joint", "9", "--path", "paper_fig9", "--out", str(out)]) == 0
    )
    text = capsys.readouterr().out
    assert "9^4 = 6,561 configurations" in text and "path paper_fig9" in text
    rows = (out / "torque_map.csv").read_text().splitlines()
    assert len(rows) == 5
    grid = snakeik.dynamics.joint_grid(snakeik.preset("paper-4link"), 9)
    expected = np.abs(snakeik.dynamics.gravity_torques(snakeik.preset("paper-4link"), grid)).max(axis=0)
    assert np.allclose([float(r.split(",")[1]) for r in rows[1:]], expected, rtol=1e-12)
    assert (out / "path_torques.csv").stat().st_size > 0 and (out / "torques.png").stat().st_size > 0


def test_cli_torques_bad_robot_is_one_line(tmp_path, capsys):
    assert main(["torques", "no-such-robot", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("snakeik torques: error:") and err.count("\n") == 1


def test_reproduce_includes_fig10():
    from snakeik.paper.reproduce.runner import EXPERIMENTS

    assert EXPERIMENTS["fig10"] == "exp_fig10"


def test_figure_falls_back_to_matplotlib_and_says_so(tmp_path, monkeypatch):
    from snakeik.paper.experiments.fig10 import fig10_figure
    from snakeik.sim import render

    res = fig10_experiment(trials=2, seed=0, show_progress=False)
    path, note = fig10_figure(res, tmp_path / "plain.png", render=False)
    assert path.stat().st_size > 0 and "matplotlib" in note
    monkeypatch.setattr(render, "BACKENDS", ("no-such-gl",))
    monkeypatch.setattr(
        render,
        "render_postures",
        lambda *a, _r=render.render_postures, **k: _r(*a, **k, backends=("no-such-gl",)),
    )
    path, note = fig10_figure(res, tmp_path / "fallback.png")
    assert path.stat().st_size > 0
    assert note.startswith("MuJoCo offscreen rendering unavailable") and note.endswith("matplotlib fallback")


# ---------------------------------------------------------------------------------- the figure
@pytest.fixture(scope="module")
def small_result():
    return fig10_experiment(trials=TRIALS, show_progress=False)


@pytest.mark.parametrize("rendered", [False, True])
def test_figure_axes_are_labelled_and_the_offsets_visible(small_result, rendered):
    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

    from snakeik.paper.experiments.fig10_plot import SCALE_BAR_MM, Pictures, build_fig10, offset_axes
    from snakeik.plotting import _plt, text_overlaps, unlabelled_axes

    res = small_result
    # a stand-in picture: 90 px wide, 0.5 px per mm (so a 180 mm wide view)
    pictures = Pictures([np.full((60, 90, 3), 230, np.uint8)] * 4, "test", (0.5,) * 4) if rendered else None
    fig = build_fig10(res, pictures)
    try:
        assert unlabelled_axes(fig) == [] and text_overlaps(fig, pad_px=1.0) == []
        assert len(fig.axes) == 4 + 4 + 2  # postures, offsets per posture, histogram, budget
        posture_axes = [ax for ax in fig.axes if "target (" in ax.get_title()]
        assert len(posture_axes) == 4
        assert all(not ax.axison for ax in posture_axes) == rendered  # pictures have no axes
        offset_axes_ = [ax for ax in fig.axes if "the scale of (" in ax.get_title()]
        assert [ax.get_title()[:4] for ax in offset_axes_] == ["(e) ", "(f) ", "(g) ", "(h) "]
        robot = snakeik.preset("paper-4link")
        width_in = fig.get_figwidth()
        for i, ax in enumerate(offset_axes_):
            # every trial's offset (measured - FK(q_IK)) across the arm and vertically, in mm
            frame = offset_axes(snakeik.model.kinematics.fk_joints(robot, res.budget.q_ik[i]))
            drawn = ax.collections[0].get_offsets()
            np.testing.assert_allclose(drawn, (res.budget.offset[i] @ frame.T)[:, :2], atol=1e-12)
            assert "(mm)" in ax.get_xlabel() and "(mm)" in ax.get_ylabel()
            # magnified: sub-millimetre offsets span a visible part of a few-mm window, all inside it
            lo, hi = ax.get_xlim()
            assert 1.0 < hi - lo < 6.0 and np.abs(drawn).max() <= hi
            # a scale bar of SCALE_BAR_MM, labelled in mm, drawn in data units
            bars = [a for a in ax.artists if isinstance(a, AnchoredSizeBar)]
            assert len(bars) == 1 and bars[0].txt_label.get_text() == f"{SCALE_BAR_MM:g} mm"
            # the title's magnification: inch per mm here over inch per mm in the posture panel,
            # recomputed from the drawn boxes (a picture: its width / 90 px * 0.5 px/mm)
            pic = posture_axes[i]
            here = ax.get_position().width * width_in / (hi - lo)
            there = (
                pic.get_position().width * width_in / 90 * 0.5
                if rendered
                else pic.get_position().width * width_in / np.ptp(pic.get_xlim())
            )
            zoom = int(ax.get_title().split("\u00d7")[1].split()[0])
            assert abs(zoom - here / there) <= 0.5 and zoom > 10
            # the mean offset vector, in mm, as the title says
            norm = np.linalg.norm(res.budget.offset[i].mean(axis=0))
            assert f"mean vector {norm:.2f} mm" in ax.get_title()
        hist = next(ax for ax in fig.axes if "offset magnitudes" in ax.get_title())
        assert "(mm)" in hist.get_xlabel() and "no values" in hist.get_title()
        # one step histogram per posture over every trial's |offset|, its mean in the legend
        assert len(hist.patches) == 4
        means = np.linalg.norm(res.budget.offset, axis=-1).mean(axis=1)
        legend = [t.get_text() for t in hist.get_legend().get_texts()]
        assert legend == [f"{lab}: mean {m:.2f} mm" for lab, m in zip(res.labels, means, strict=True)]
        assert (
            fig._suptitle.get_text().startswith("Fig. 10")
            and f"seed {res.budget.seed}" in fig._suptitle.get_text()
        )
    finally:
        _plt().close(fig)


def test_rendered_postures_fill_their_pictures_without_a_dark_band(small_result):
    from snakeik.paper.experiments.fig10_plot import PICTURE_ASPECT, render_fitted

    pictures = render_fitted(small_result)
    if pictures.images is None:  # no OpenGL on this machine: the figure draws top views and says so
        assert "unavailable" in pictures.note
        return
    assert len(pictures.images) == 4 and pictures.note.startswith("rendered by MuJoCo")
    for im, px_per_mm in zip(pictures.images, pictures.px_per_mm, strict=True):
        top = im[: max(im.shape[0] // 20, 1)]
        assert top.mean() > 150  # the floor, not the dark sky, behind the top of the picture
        assert abs(im.shape[1] / im.shape[0] - PICTURE_ASPECT) < 0.02  # one shape for all four
        floor = np.median(im.reshape(-1, 3), axis=0)
        ys, xs = np.nonzero(np.abs(im.astype(float) - floor).sum(axis=-1) > 60)
        # the robot and its shadow span most of the (cropped) picture
        assert np.ptp(np.percentile(xs, [1, 99])) > 0.7 * im.shape[1]
        assert np.ptp(np.percentile(ys, [1, 99])) > 0.5 * im.shape[0]
        # the 128 mm robot is some 50-150 mm across in the picture (foreshortened, not cropped away)
        assert 40 < im.shape[1] / px_per_mm < 250
