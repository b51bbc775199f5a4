"""`snakeik reproduce`: a small quick run into a tmp dir, checked against the paper's CSVs and FK."""

from __future__ import annotations

import csv
import functools
import json
import re
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

import snakeik
from snakeik.cli import main
from snakeik.paper import printed_tables as paper_data
from snakeik.paper.reproduce import EXPERIMENTS, Table, reproduce
from snakeik.paper.reproduce.runner import ScopeMismatch
from snakeik.paper.reproduce.sweep import bin_counts, convergence_curve
from snakeik.paper.reproduce.tables import fmt, to_csv, to_markdown

#: Workspace targets and timed calls of the test run (smaller than --quick's defaults).
N_TARGETS = 150
N_TIMED = 4
#: Every method the reproduction solves over a workspace, by (method, module links).
WORKSPACE_SOLVES = {("paper", 2), ("exact", 2)} | {
    (m, 4) for m in ("paper", "exact", "svd-dls", "dls", "jacobian-transpose", "ccd", "fabrik")
}
#: Our paper method on the seeded 150-target subsamples (seed 20170101), reached at 1 / 3 mm:
#: a regression pin, recomputed independently in test_table4_counts_match_an_independent_solve.
PAPER_METHOD_REACHED = {2: (150, 150), 4: (41, 69)}


def _csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _num(s):
    return float(s) if s != "" else np.nan


def _vec(row, col, k):
    return np.array([_num(row[f"{col}[{i + 1}]"]) for i in range(k)])


@pytest.fixture(scope="module")
def solve_calls():
    """The batched snakeik.solve calls of the module's reproduce run, by (method, links, targets).

    Every workspace batch goes through ``snakeik.paper.workspace.run_batch``, which calls
    ``snakeik.solve`` (bound in that module as ``solve``); the counter wraps it there.
    """
    import snakeik.paper.workspace as workspace

    calls = Counter()
    real = workspace.solve

    @functools.wraps(real)
    def counting(robot, targets, method="exact", **options):
        calls[(snakeik.ik.registry.resolve_method(method), robot.n, len(targets))] += 1
        return real(robot, targets, method=method, **options)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(workspace, "solve", counting)
        yield calls


@pytest.fixture(scope="module")
def figure_checks():
    """What each figure of the module's reproduce run looks like as matplotlib objects, by file name.

    Every figure is saved through ``snakeik.plotting.save``; the wrapper inspects the figure
    (axis labels, overlapping texts, title, 3-D panels) before saving it.
    """
    import snakeik.paper.reproduce.figures as figures
    import snakeik.plotting as plotting

    checks = {}
    real = plotting.save

    def checking(fig, path):
        suptitle = getattr(fig, "_suptitle", None)
        checks[Path(path).name] = {
            "unlabelled": plotting.unlabelled_axes(fig),
            "overlaps": plotting.text_overlaps(fig, pad_px=1.0),
            "panels": plotting.panel_overlaps(fig),
            "title": suptitle.get_text() if suptitle is not None else fig.axes[0].get_title(),
            "axes3d": sum(hasattr(ax, "get_zlabel") for ax in fig.axes),
            "axes": len(fig.axes),
        }
        real(fig, path)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(plotting, "save", checking)
        mp.setattr(figures, "save", checking)
        yield checks


@pytest.fixture(scope="module")
def run(tmp_path_factory, solve_calls, figure_checks):
    out = tmp_path_factory.mktemp("reproduce")
    outcomes = reproduce(out, quick=True, targets=N_TARGETS, timing_samples=N_TIMED, show_progress=False)
    return out, {o.name: o for o in outcomes}


def test_each_workspace_is_solved_once_per_run(run, solve_calls):
    # Table 4, Table 5 and Figs. 11-13 share one batch per (method, workspace): the batches
    # of N_TARGETS targets are the workspace solves (Table 3's batches have 5 and 10 rows).
    # Before the cache was shared, the paper method's 4-link workspace was solved three times.
    workspace = {(m, n): k for (m, n, size), k in solve_calls.items() if size == N_TARGETS}
    assert workspace == {key: 1 for key in WORKSPACE_SOLVES}


def test_every_experiment_ran_and_wrote_its_files(run):
    out, outcomes = run
    assert list(outcomes) == list(EXPERIMENTS)
    for o in outcomes.values():
        assert o.error is None, o.error
        for p in o.tables + o.figures:
            assert p.is_file() and p.stat().st_size > 0, p
    readme = (out / "README.md").read_text()
    assert "quick: 150 of 194,481 workspace targets" in readme
    for key in ("cpu", "cores", "python", "numpy"):
        assert f"| {key} |" in readme
    for o in outcomes.values():
        assert o.title in readme
        for p in o.tables:
            if p.suffix == ".md":
                assert f"({p.name})" in readme
    summary = json.loads((out / "summary.json").read_text())
    assert summary["settings"] == {
        "quick": True,
        "targets": N_TARGETS,
        "timing_samples": N_TIMED,
        "seed": snakeik.paper.workspace.QUICK_SEED,
    }
    assert [e["name"] for e in summary["experiments"]] == list(EXPERIMENTS)


def test_table3_paper_columns_are_the_papers_and_ours_satisfy_fk(run):
    out, _ = run
    t3 = paper_data.table3()
    angles, tips = _csv(out / "table3_angles.csv"), _csv(out / "table3_tips.csv")
    assert [int(r["id"]) for r in angles] == list(range(1, 16))
    robots = {2: snakeik.preset("paper-2link"), 4: snakeik.preset("paper-4link")}
    for i, (ra, rt) in enumerate(zip(angles, tips, strict=True)):
        n = int(ra["links"])
        assert n == t3["module_links"][i] == (2 if i < 5 else 4)
        np.testing.assert_array_equal(_vec(ra, "θ paper", n), t3["theta"][i, :n])
        np.testing.assert_array_equal(_vec(ra, "target (mm)", 3), t3["target"][i])
        np.testing.assert_array_equal(_vec(rt, "tip paper", 3), t3["actual"][i])
        assert float(rt["e paper"]) == t3["err_mm"][i]
        # the paper's printed angles land within 1.3 mm of its targets (its own worst row: 1.264 mm)
        assert float(rt["e of FK(θ paper)"]) <= 1.3
        for label, method in (
            ("paper method", "paper"),
            ("exact", "exact"),
            ("exact nearest θ paper", "exact"),
        ):
            q = _vec(ra, f"θ ours: {label}", n)
            tip = snakeik.fk(robots[n], q)  # an independent recomputation from the written angles
            if f"tip ours: {label}[1]" in rt:
                np.testing.assert_allclose(_vec(rt, f"tip ours: {label}", 3), tip, atol=1e-9)
            assert float(rt[f"e ours: {label}"]) == pytest.approx(
                np.linalg.norm(tip - t3["target"][i]), abs=1e-9
            )
            if method == "exact" and n == 4:  # the 4-link targets are interior points: reached exactly
                assert float(rt[f"e ours: {label}"]) <= 1e-6
            elif method == "exact":
                # the 2-link workspace is a surface; the printed targets, rounded to 1e-3 mm per
                # coordinate, lie within sqrt(3) * 0.5e-3 mm of it
                assert float(rt[f"e ours: {label}"]) <= np.sqrt(3) * 0.5e-3


def test_table4_counts_are_consistent_and_paper_columns_match(run):
    out, _ = run
    rows = _csv(out / "table4_workspace.csv")
    assert [(r["module"], float(r["threshold (mm)"])) for r in rows] == [
        ("2-link", 1.0),
        ("2-link", 3.0),
        ("4-link", 1.0),
        ("4-link", 3.0),
    ]
    printed = {(r["configuration"][:3], float(r["error_threshold_mm"])): r for r in paper_data.table4()}
    for r in rows:
        assert int(r["targets: ours"]) == N_TARGETS
        p = printed.get(("two" if r["module"] == "2-link" else "fou", float(r["threshold (mm)"])))
        if p is None:
            assert r["reached: paper"] == ""
        else:
            assert int(r["reached: paper"]) == int(p["points_reached"])
            assert float(r["% paper"]) == float(p["reachability_percent"])
        n = 2 if r["module"] == "2-link" else 4
        k = int(r["reached: paper method"])
        assert k == PAPER_METHOD_REACHED[n][0 if float(r["threshold (mm)"]) == 1.0 else 1]
        for label in ("paper method", "exact"):
            assert float(r[f"% {label}"]) == pytest.approx(100.0 * int(r[f"reached: {label}"]) / N_TARGETS)
    # every workspace target is FK of the grid, hence reachable: the exact solver reaches all
    assert all(int(r["reached: exact"]) == N_TARGETS for r in rows)


def _independent_subsample(n_links):
    """The seeded share of a Table 4 grid, built here from the paper's text, not snakeik.paper."""
    if n_links == 2:
        values = -np.pi + 2 * np.pi * np.arange(441) / 441
    else:
        values = np.round(np.arange(-10, 11) * 0.3, 10)
    grid = np.stack([m.ravel() for m in np.meshgrid(*([values] * n_links), indexing="ij")], axis=-1)
    idx = np.sort(
        np.random.default_rng(snakeik.paper.workspace.QUICK_SEED).choice(len(grid), N_TARGETS, replace=False)
    )
    return snakeik.fk(snakeik.preset(f"paper-{n_links}link"), grid[idx])


@pytest.mark.parametrize("n_links", [2, 4])
def test_table4_counts_match_an_independent_solve(run, n_links):
    out, _ = run
    targets = _independent_subsample(n_links)
    err = snakeik.solve(snakeik.preset(f"paper-{n_links}link"), targets, method="paper").error_mm
    ours = tuple(int(np.count_nonzero(err <= t)) for t in (1.0, 3.0))
    assert ours == PAPER_METHOD_REACHED[n_links]
    rows = [r for r in _csv(out / "table4_workspace.csv") if r["module"] == f"{n_links}-link"]
    assert [int(r["reached: paper method"]) for r in rows] == list(ours)


def test_table5_bins_sum_to_the_targets_and_paper_columns_match(run):
    out, _ = run
    acc = _csv(out / "table5_accuracy.csv")
    printed = paper_data.table5()
    assert len(acc) == 7
    by_label = {r["method"]: r for r in acc}
    assert (
        by_label["Jacobian DLS"]["e ≤ 1 mm: paper"]
        == next(p for p in printed if p["method"] == "jacobian_dls")["e_le_1mm"]
    )
    assert by_label["paper method (geometric)"]["e > 3 mm: paper"] == "974"
    assert by_label["exact (snakeik)"]["e ≤ 1 mm: paper"] == ""  # the paper had no exact solver
    for r in acc:
        counts = [int(r[c]) for c in ("e ≤ 1 mm: ours", "1 < e ≤ 3: ours", "e > 3 mm: ours")]
        assert sum(counts) == N_TARGETS
        assert float(r["% ≤ 1 mm: ours"]) == pytest.approx(100.0 * counts[0] / N_TARGETS)
    for r in _csv(out / "table5_time_paper_bins.csv"):
        assert sum(
            float(r[c]) for c in ("t ≤ 0.1 s: ours", "0.1 < t ≤ 1 s: ours", "t > 1 s: ours")
        ) == pytest.approx(100.0)
    for r in _csv(out / "table5_time_fine_bins.csv"):
        assert int(r["timed calls"]) == N_TIMED
        assert float(r["median (µs)"]) <= float(r["max (µs)"])


def test_non_timing_cells_are_deterministic(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        reproduce(
            out,
            quick=True,
            only="table3,workspace",
            targets=60,
            timing_samples=2,
            figures=False,
            show_progress=False,
        )
    for name in ("table3_angles", "table3_tips", "table4_workspace"):
        assert (a / f"{name}.csv").read_text() == (b / f"{name}.csv").read_text()


def test_failing_experiment_is_reported_and_others_still_run(tmp_path, monkeypatch):
    import snakeik.paper.reproduce.exp_workspace as exp

    def boom(settings):
        raise RuntimeError("deliberate failure")

    monkeypatch.setattr(exp, "run", boom)
    outcomes = reproduce(tmp_path, only="table3,workspace", targets=20, figures=False, show_progress=False)
    assert outcomes[0].error is None
    assert "RuntimeError: deliberate failure" in outcomes[1].error
    readme = (tmp_path / "README.md").read_text()
    assert "deliberate failure" in readme
    assert "`table3` — ok" in readme and "`workspace` — FAILED" in readme


def test_cli_exits_1_when_an_experiment_fails(tmp_path, monkeypatch, capsys):
    import snakeik.paper.reproduce.exp_workspace as exp

    def boom(settings):
        raise RuntimeError("deliberate failure")

    monkeypatch.setattr(exp, "run", boom)
    rc = main(["reproduce", "--only", "workspace", "--no-figures", "--no-progress", "--out", str(tmp_path)])
    assert rc == 1
    out = capsys.readouterr().out
    assert "workspace: FAILED" in out and "RuntimeError: deliberate failure" in out


def test_cli_quick_only(tmp_path, capsys):
    rc = main(
        [
            "reproduce",
            "--quick",
            "--targets",
            "30",
            "--only",
            "table3",
            "--no-figures",
            "--no-progress",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    assert f"results: {tmp_path / 'README.md'}" in capsys.readouterr().out
    assert (tmp_path / "table3_tips.md").is_file()
    assert not list(tmp_path.glob("*.png"))
    assert (
        "`snakeik reproduce --quick --targets 30 --no-figures --only table3 --out"
        in (tmp_path / "README.md").read_text()
    )


@pytest.mark.parametrize(
    "only, message",
    [
        ("table9", "only: unknown experiment(s) ['table9']; known: table3,"),
        (",", "only: no experiment named in ','; known: table3,"),
    ],
)
def test_bad_only_names_raise(tmp_path, only, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        reproduce(tmp_path, only=only)


def test_cli_bad_only_exits_2(tmp_path, capsys):
    assert main(["reproduce", "--only", "nope", "--out", str(tmp_path)]) == 2
    assert "snakeik reproduce: error: only: unknown experiment(s) ['nope']" in capsys.readouterr().err


@pytest.mark.parametrize(
    "kw, message",
    [
        ({"targets": 0}, "targets must be a positive integer, got 0"),
        ({"timing_samples": -1}, "timing_samples must be a positive integer"),
    ],
)
def test_bad_sizes_raise(tmp_path, kw, message):
    with pytest.raises(ValueError, match=message):
        reproduce(tmp_path, **kw)


def test_bin_counts_are_right_closed_like_the_papers_bins():
    # Table 5: e <= 1, 1 < e <= 3, e > 3
    assert bin_counts([0.0, 1.0, 1.0000001, 3.0, 3.5, 100.0], (1.0, 3.0)) == [2, 2, 2]
    assert bin_counts([], (1.0, 3.0)) == [0, 0, 0]


def test_convergence_curve_hand_case():
    secs = [0.1, 0.2, 0.3, 0.4]
    err = [0.5, 2.0, 0.9, 0.1]  # the 0.2 s call did not converge
    np.testing.assert_allclose(
        convergence_curve(secs, err, 1.0, [0.05, 0.1, 0.25, 0.3, 1.0]), [0.0, 25.0, 25.0, 50.0, 75.0]
    )


def test_table_writers_spread_sequences_and_keep_blanks():
    # a blank (None) in a sequence column fills all its CSV cells, e.g. Table 2's VP_M of a two-link row
    t = Table(
        name="t",
        title="T",
        columns=("id", "q", "e"),
        rows=[(1, (0.5, -0.25), 1e-4), (2, None, None)],
        digits={"q": ".2f"},
        timing={"e"},
    )
    assert to_csv(t).splitlines() == ["id,q[1],q[2],e", "1,0.5,-0.25,0.0001", "2,,,"]
    md = to_markdown(t)
    assert "| 1 | 0.50, -0.25 | 1.000e-04 |" in md
    assert "| 2 |  |  |" in md
    assert "Timing columns (`e`)" in md


def test_table_rejects_ragged_rows():
    with pytest.raises(ValueError, match=r"table 'x': row 1 has 1 cells, expected 2"):
        Table(name="x", title="X", columns=("a", "b"), rows=[(1, 2), (3,)])


@pytest.mark.parametrize(
    "value, text",
    [
        (172338, "172,338"),
        (974, "974"),
        (0.0, "0"),
        (88.6121, "88.61"),
        (6.71e-4, "6.710e-04"),
        (np.nan, ""),
        (None, ""),
        ("x", "x"),
    ],
)
def test_fmt(value, text):
    assert fmt(value) == text


@pytest.mark.parametrize(
    "value, spec, text",
    [(-0.0001, ".3f", "0.000"), (-0.0, ".3f", "0.000"), (-0.002, ".3f", "-0.002"), (1.0, "g", "1")],
)
def test_fmt_spec_has_no_negative_zero(value, spec, text):
    assert fmt(value, spec) == text


def test_path_table_states_the_papers_outcome_next_to_ours(run):
    out, _ = run
    rows = {r["run"]: r for r in _csv(out / "fig9_path.csv")}
    assert rows["paper method, plain IK"]["paper"] == "collides: link 4 on P1–P2, link 2 on P2–P3"
    assert rows["paper method, with avoidance"]["paper"] == "no collision"
    # ours, pinned: (colliding via-points, colliding transitions) of the built-in scene; the paper's
    # outcome holds: plain IK with the paper method collides, avoidance removes every collision
    collisions = {
        "paper method, plain IK": (8, 9),
        "paper method, with avoidance": (0, 0),
        "exact, plain IK": (2, 3),
        "exact, with avoidance": (0, 0),
    }
    for label, (via, transitions) in collisions.items():
        r = rows[label]
        assert (int(r["colliding via-points"]), int(r["colliding transitions"])) == (via, transitions)
        pairs = r["ours: collisions (via-point or transition: link × organ)"]
        assert (pairs == "none") == (via + transitions == 0)
        assert r["via-points reached"].endswith("/10")  # the paper's 10 via-points
        assert (float(r["min clearance (mm)"]) < 0) == (via + transitions > 0)
    plain = rows["paper method, plain IK"]["ours: collisions (via-point or transition: link × organ)"]
    assert "P1-P2: link 4 × A" in plain and "P2-P3: link 2 × B" in plain
    via = _csv(out / "fig9_via_points.csv")
    assert [r["via-point"] for r in via] == [f"P{i}" for i in range(1, 11)]
    # Eq. 18's path: every via-point on the sphere |p - (30, 25, 55)|^2 = 33
    pts = np.array([_vec(r, "target (mm)", 3) for r in via])
    np.testing.assert_allclose(np.sum((pts - [30.0, 25.0, 55.0]) ** 2, axis=1), 33.0, rtol=1e-9)


def test_follow_table_has_one_column_per_run(run):
    out, _ = run
    rows = _csv(out / "follow_the_lead.csv")
    assert rows[0]["metric"] == "insertion step (mm)" and rows[0]["paper"] == "one module length per step"
    ours = [c for c in rows[0] if c.startswith("ours: ")]
    assert len(ours) >= 2
    steps = [float(rows[0][c]) for c in ours]
    assert steps[0] > steps[1] > 0  # module steps first, then the finer steps
    repeat = {
        c: float(next(r for r in rows if r["metric"].startswith("follower vs predecessor"))[c]) for c in ours
    }
    assert repeat[ours[0]] <= 1e-6  # at module-length steps each follower repeats its predecessor's pose


def test_table2_paper_columns_are_the_papers(run):
    out, _ = run
    t2 = paper_data.table2()
    rows = _csv(out / "table2_virtual_points.csv")
    assert [int(r["id"]) for r in rows] == list(range(1, 16))
    for i, r in enumerate(rows):
        np.testing.assert_array_equal(_vec(r, "VP_C1 paper", 3), t2["vpc1"][i])
        if int(r["links"]) == 4:
            np.testing.assert_array_equal(_vec(r, "VP_M paper", 3), t2["vpm"][i])
            np.testing.assert_array_equal(_vec(r, "VP_C2 paper", 3), t2["vpc2"][i])
            # VP_C1 is the tip of link 1 (11 mm) in the base plane z = 0 (Table 2 prints z = 0)
            vp = _vec(r, "VP_C1 ours", 3)
            assert np.linalg.norm(vp) == pytest.approx(11.0, abs=1e-9) and vp[2] == pytest.approx(
                0.0, abs=1e-9
            )


# ------------------------------------------------------------- --only into a folder with an earlier run
_SMALL = {"quick": True, "targets": 30, "timing_samples": 2, "figures": False, "show_progress": False}


def test_only_run_merges_into_a_run_of_the_same_scope(tmp_path):
    reproduce(tmp_path, only="table3,path", **_SMALL)
    first = json.loads((tmp_path / "summary.json").read_text())
    table3_tips = (tmp_path / "table3_tips.md").read_text()
    reproduce(tmp_path, only="path", **_SMALL)
    merged = json.loads((tmp_path / "summary.json").read_text())
    # both experiments are still listed, in run order; table3's record is the first run's, untouched
    assert [e["name"] for e in merged["experiments"]] == ["table3", "path"]
    assert merged["experiments"][0] == first["experiments"][0]
    assert merged["settings"] == first["settings"]
    assert (tmp_path / "table3_tips.md").read_text() == table3_tips
    readme = (tmp_path / "README.md").read_text()
    assert "## Tables 2–3 / Fig. 8" in readme and "## Fig. 9" in readme
    assert readme.count("kept from the run of") == 1  # the table3 section says where it comes from
    assert "this run: path" in readme and "table3 kept from earlier runs of the same scope" in readme
    assert "--only table3,path" in readme  # the command that makes this folder


def test_only_run_onto_another_scope_is_refused_and_changes_nothing(tmp_path, capsys):
    reproduce(tmp_path, only="table3", **_SMALL)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(
        ScopeMismatch, match=re.escape("holds a run of scope (quick, 30 targets, 2 timed calls")
    ):
        reproduce(tmp_path, only="table3", **(_SMALL | {"targets": 40}))
    # the CLI: a full-scope run onto the quick folder is one line, exit 2, before any experiment runs
    assert main(["reproduce", "--only", "path", "--no-figures", "--no-progress", "--out", str(tmp_path)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.count("\n") == 0 and err.startswith("snakeik reproduce: error: out:")
    assert "this run asks for (full, 194,481 targets, 500 timed calls, seed 20170101)" in err
    assert "use another --out" in err and "path:" not in captured.out
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_only_run_onto_an_unmergeable_summary_is_refused(tmp_path):
    # a summary.json from before per-experiment records (what docs/results held up to 0.2)
    old = {
        "settings": {
            "quick": True,
            "targets": 30,
            "timing_samples": 2,
            "seed": snakeik.paper.workspace.QUICK_SEED,
        },
        "experiments": [
            {"name": "table3", "title": "t", "ok": True, "seconds": 1.0, "tables": [], "figures": []}
        ],
    }
    (tmp_path / "summary.json").write_text(json.dumps(old))
    with pytest.raises(ScopeMismatch, match="older snakeik whose records cannot be merged"):
        reproduce(tmp_path, only="path", **_SMALL)
    (tmp_path / "summary.json").write_text("{not json")
    with pytest.raises(ScopeMismatch, match="is not a readable reproduce summary"):
        reproduce(tmp_path, only="path", **_SMALL)


# ------------------------------------------------------------------------------ figures for a paper
def test_every_figure_has_labelled_axes_legible_texts_and_a_title(run, figure_checks):
    _, outcomes = run
    pngs = sorted(p.name for o in outcomes.values() for p in o.figures)
    assert len(pngs) == 8 and sorted(figure_checks) == pngs  # every figure went through the check
    for name, check in figure_checks.items():
        assert check["unlabelled"] == [], name  # every data panel: x, y (and z) labelled
        assert check["overlaps"] == [], name  # no two labels (e.g. via-points) or titles overlap
        assert check["panels"] == [], name  # no 3-D box, tick label or z label runs into a neighbour
        assert check["title"].startswith(("Fig. ", "Follow-the-lead")), name


def test_fig8_and_fig9_panels(run, figure_checks):
    assert figure_checks["fig8_postures.png"]["axes3d"] == 15  # one 3-D panel per Table 3 row
    fig9 = figure_checks["fig9_path.png"]
    # every run of the path experiment is drawn (the exact method's plain run was missing),
    # plus the via-points from above and the clearance per via-point
    from snakeik.paper.reproduce.exp_path import RUNS

    assert fig9["axes3d"] == len(RUNS) == 4 and fig9["axes"] == len(RUNS) + 2


def test_figure_checks_catch_overlapping_labels_and_missing_axis_labels():
    from snakeik.plotting import _plt, new_3d_axes, panel_overlaps, text_overlaps, unlabelled_axes

    plt = _plt()
    fig, ax = plt.subplots()
    ax.text(0.5, 0.5, "P1")
    ax.text(0.51, 0.5, "P2")
    ax.text(0.1, 0.1, "far")
    assert text_overlaps(fig) == [("P1", "P2")]
    assert unlabelled_axes(fig) == ["(untitled): missing x", "(untitled): missing y"]
    plt.close(fig)
    # the old Fig. 9: ten via-point labels on a 5.7 mm circle in a 90 mm 3-D view
    fig, ax = new_3d_axes("via-points")
    t = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    for i, (x, y) in enumerate(zip(30 + 5.7 * np.cos(t), 25 + 5.7 * np.sin(t), strict=True)):
        ax.text(x, y, 55.0, f"P{i + 1}", fontsize=6)
    ax.set_xlim(-30, 60), ax.set_ylim(-30, 60), ax.set_zlim(-10, 80)
    assert unlabelled_axes(fig) == [] and len(text_overlaps(fig)) >= 3
    plt.close(fig)
    # a 3-D axes without its labels is unlabelled (its `axison` is always False)
    fig, ax = new_3d_axes("bare")
    ax.set_xlabel(""), ax.set_ylabel(""), ax.set_zlabel("")
    assert unlabelled_axes(fig) == ["bare: missing x", "bare: missing y", "bare: missing z"]
    plt.close(fig)
    # an enlarged 3-D box runs into the panels beside it; its z label into the next y label
    fig = plt.figure(figsize=(8, 4))
    grid = fig.add_gridspec(1, 3, wspace=0.0)
    for i in range(2):
        ax = fig.add_subplot(grid[0, i], projection="3d", title=f"3-D {i}")
        ax.set_box_aspect((1, 1, 1), zoom=1.3)
        ax.set_zlabel("z (mm)")
    fig.add_subplot(grid[0, 2], title="2-D", ylabel="y (mm)")
    assert panel_overlaps(fig) == [("3-D 0", "3-D 1"), ("3-D 1", "2-D")]
    plt.close(fig)
    fig = plt.figure(figsize=(8, 4))
    grid = fig.add_gridspec(1, 3, wspace=0.5)
    for i in range(3):  # titles wider than their panels are text_overlaps' business, not this one's
        fig.add_subplot(grid[0, i], title=f"{i}: a title much wider than its own panel", ylabel="y (mm)")
    assert panel_overlaps(fig) == []
    plt.close(fig)
