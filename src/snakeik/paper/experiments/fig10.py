"""Fig. 10: the prototype experiment, reproduced on the MuJoCo digital twin with an error budget.

The paper (section "Experimental results") sets the joint angles its IK computes for the last
three targets of Table 2 (rows 13-15) on the four-link prototype, starting from the default
posture, and records the tip with an NDI passive marker and a Polaris Spectra.  It shows the
postures (Fig. 10a-d) with "error offsets" annotated but prints no numbers.  Here the same
four postures go through :mod:`snakeik.sim`: the twin settles under gravity with backlash and
encoder quantisation, the tracker measures, a fiducial registration maps the measurement into
the robot frame, and N Monte Carlo trials split the tip error into IK, mechanism, tracker and
registration terms (:mod:`snakeik.sim.budget`).

Run ``python -m snakeik.paper.experiments.fig10 --trials 200`` (or ``snakeik experiment
fig10``).  Lengths in mm, angles in rad.

References
----------
Omisore et al. (2017), section "Experimental results", Fig. 10 and Table 2.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from snakeik.ik.registry import solve
from snakeik.model.actuator import ActuatorModel
from snakeik.model.kinematics import fk
from snakeik.model.mass import MassModel
from snakeik.model.presets import preset
from snakeik.model.robot import Robot
from snakeik.paper import printed_tables
from snakeik.paper.experiments.fig10_result import Fig10Result
from snakeik.paper.reproduce.tables import Table, to_markdown, write_table
from snakeik.paper.workspace import QUICK_SEED
from snakeik.sim.budget import TERMS, ErrorSources, run_budget
from snakeik.sim.tracker import TrackerModel

__all__ = [
    "ABLATIONS",
    "DEFAULT_SEED",
    "DEFAULT_TRIALS",
    "FIG10_ROWS",
    "Fig10Result",
    "ablation_table",
    "budget_table",
    "fig10_experiment",
    "fig10_figure",
    "fig10_postures",
    "main",
    "points_table",
    "run_ablation",
    "run_file_name",
    "write_runs",
    "write_tables",
]

Array = NDArray[np.float64]

#: Table 2 rows the paper set on the prototype (its last three targets).
FIG10_ROWS = (13, 14, 15)

#: Seed of the Monte Carlo when none is given: the seed of ``snakeik reproduce``
#: (:data:`snakeik.paper.workspace.QUICK_SEED`), so ``snakeik experiment fig10`` and the
#: reproduction (hence the README's Fig. 10 numbers, generated from docs/results) agree.
DEFAULT_SEED = QUICK_SEED
#: Monte Carlo trials per posture of ``snakeik experiment fig10`` and of a full reproduction.
DEFAULT_TRIALS = 200

#: Sampling interval of a recorded twin run (``--save-runs``), s of simulated time.
RUN_RECORD_EVERY_S = 5e-3

#: Switch-off variants of the budget check: label -> the sources left on.
ABLATIONS: dict[str, ErrorSources] = {
    "all sources": ErrorSources(),
    "no backlash": ErrorSources(backlash=False),
    "no quantisation": ErrorSources(quantisation=False),
    "no gravity": ErrorSources(gravity=False),
    "no tracker noise": ErrorSources(tracker_noise=False),
    "no registration noise": ErrorSources(registration_noise=False),
    "ideal mechanism": ErrorSources(backlash=False, quantisation=False, gravity=False),
}

_TERM_LABEL = {
    "ik": "IK",
    "mechanism": "mechanism",
    "tracker": "tracker",
    "registration": "registration",
    "offset": "offset vs model",
    "total": "total vs target",
}


def fig10_postures(method: str = "paper", robot: Robot | None = None) -> tuple[tuple[str, ...], Array, Array]:
    """The four postures: the default (straight) posture and the IK of Table 2 rows 13-15.

    Parameters
    ----------
    method : {"paper", "exact"}
        IK method.  ``exact`` resolves the redundancy closest to the default posture.
    robot : Robot, optional
        Default ``paper-4link``.

    Returns
    -------
    labels : tuple of str
    targets : ndarray, shape (4, 3)
        The default posture's tip, then the three printed targets, mm.
    q : ndarray, shape (4, 4)
        Joint angles, rad.
    """
    if method not in ("paper", "exact"):
        raise ValueError(f"method must be 'paper' or 'exact', got {method!r}")
    robot = preset("paper-4link") if robot is None else robot
    t2 = printed_tables.table2()
    rows = [int(np.flatnonzero(t2["id"] == r)[0]) for r in FIG10_ROWS]
    targets = np.vstack([fk(robot, np.zeros(robot.n)), t2["target"][rows]])
    options: dict[str, Any] = {"reference": np.zeros(robot.n)} if method == "exact" else {}
    res = solve(robot, targets[1:], method=method, **options)
    q = np.vstack([np.zeros(robot.n), res.q])
    labels = ("default", *(f"row {r}" for r in FIG10_ROWS))
    return labels, targets, q


def fig10_experiment(
    *,
    method: str = "paper",
    trials: int = DEFAULT_TRIALS,
    seed: int | None = None,
    sources: ErrorSources | None = None,
    actuator: ActuatorModel | None = None,
    mass: MassModel | None = None,
    tracker: TrackerModel | None = None,
    show_progress: bool | None = None,
    record_runs: bool = False,
) -> Fig10Result:
    """Run the Fig. 10 experiment on the twin.

    Parameters
    ----------
    method : {"paper", "exact"}
        IK method giving the commanded joint angles.
    trials : int
        Monte Carlo trials per posture (noise, backlash phase, registration).
    seed : int, optional
        Seed (the run is reproducible); default :data:`DEFAULT_SEED`, the reproduction's.
    sources : ErrorSources, optional
        Error sources on (default all).
    actuator, mass, tracker : optional
        Models (defaults: :meth:`ActuatorModel.default`, ``MassModel()``, ``TrackerModel()``).
    show_progress : bool, optional
        Progress bar (default: on a terminal).
    record_runs : bool
        Record the first trial of each posture (every :data:`RUN_RECORD_EVERY_S` of simulated
        time) into ``result.budget.runs`` (see :func:`write_runs`).  Off by default.

    Returns
    -------
    Fig10Result
    """
    robot = preset("paper-4link")
    labels, targets, q = fig10_postures(method, robot)
    act = ActuatorModel.default() if actuator is None else actuator
    trk = TrackerModel() if tracker is None else tracker
    t0 = time.perf_counter()
    budget = run_budget(
        robot,
        targets,
        q,
        trials=trials,
        seed=DEFAULT_SEED if seed is None else int(seed),
        sources=sources,
        actuator=act,
        mass=mass,
        tracker=trk,
        show_progress=show_progress,
        record_every_s=RUN_RECORD_EVERY_S if record_runs else None,
    )
    seconds = time.perf_counter() - t0
    ik_err = np.linalg.norm(fk(robot, q) - targets, axis=-1)
    return Fig10Result(method, labels, budget, ik_err, seconds, act, trk)


def run_ablation(
    *, method: str = "paper", trials: int = 50, seed: int | None = None, show_progress: bool | None = None
) -> dict[str, Fig10Result]:
    """:func:`fig10_experiment` once per :data:`ABLATIONS` variant (same seed: same draws; default
    :data:`DEFAULT_SEED`)."""
    return {
        label: fig10_experiment(
            method=method, trials=trials, seed=seed, sources=src, show_progress=show_progress
        )
        for label, src in ABLATIONS.items()
    }


# ---------------------------------------------------------------------------------- tables
def points_table(result: Fig10Result) -> Table:
    """Per posture: target, ideal FK tip, mean simulated tip, mean measured tip."""
    b = result.budget
    rows = []
    for i, label in enumerate(result.labels):
        rows.append(
            (
                label,
                b.targets[i],
                b.q_ik[i],
                b.ideal[i],
                b.simulated[i].mean(axis=0),
                b.measured[i].mean(axis=0),
                float(result.ik_error_mm[i]),
            )
        )
    return Table(
        name="fig10_points",
        title=f"Fig. 10 — commanded target, ideal FK tip, simulated and measured tip ({result.method} IK)",
        columns=(
            "posture",
            "target (mm)",
            "q (rad)",
            "ideal FK tip (mm)",
            "simulated tip, mean (mm)",
            "measured tip, mean (mm)",
            "IK error (mm)",
        ),
        rows=rows,
        digits={
            "target (mm)": ".3f",
            "q (rad)": ".4f",
            "ideal FK tip (mm)": ".3f",
            "simulated tip, mean (mm)": ".3f",
            "measured tip, mean (mm)": ".3f",
            "IK error (mm)": ".4f",
        },
        notes=_notes(result),
    )


def budget_table(result: Fig10Result) -> Table:
    """Per posture and error term: mean, RMS and 95th percentile of the magnitude, mm."""
    rows = []
    for i, label in enumerate(result.labels):
        for key, s in result.budget.stats(i).items():
            rows.append((label, _TERM_LABEL[key], s.mean, s.rms, s.p95, s.max))
    return Table(
        name="fig10_budget",
        title=f"Fig. 10 — error budget per posture ({result.method} IK, "
        f"{result.budget.simulated.shape[1]} trials, seed {result.budget.seed})",
        columns=("posture", "term", "mean (mm)", "RMS (mm)", "p95 (mm)", "max (mm)"),
        rows=rows,
        digits={c: ".4f" for c in ("mean (mm)", "RMS (mm)", "p95 (mm)", "max (mm)")},
        notes=(
            "Terms: IK = |fk(q_IK) - target|; mechanism = |settled twin tip - fk(q_IK)| (backlash, "
            "encoder quantisation, gravity sag); tracker = marker noise mapped through the true "
            "tracker pose; registration = what the fiducial registration adds; offset vs model = "
            "|measured - fk(q_IK)| (the paper's annotated 'error offset'); total = |measured - "
            "target|. The four term vectors add up exactly to the total vector.",
        ),
    )


def ablation_table(runs: dict[str, Fig10Result]) -> Table:
    """Mean magnitude of each term over all postures and trials, per switch-off variant."""
    rows = []
    for label, res in runs.items():
        b = res.budget
        means = [float(np.linalg.norm(b.errors[k], axis=-1).mean()) for k in TERMS]
        rows.append((label, *means, float(np.linalg.norm(b.total, axis=-1).mean())))
    any_run = next(iter(runs.values()))
    return Table(
        name="fig10_ablation",
        title=f"Fig. 10 — each error source switched off alone ({any_run.method} IK, "
        f"{any_run.budget.simulated.shape[1]} trials per posture, same seed)",
        columns=("variant", *(f"{_TERM_LABEL[k]} mean (mm)" for k in TERMS), "total mean (mm)"),
        rows=rows,
        digits={c: ".4f" for c in (*(f"{_TERM_LABEL[k]} mean (mm)" for k in TERMS), "total mean (mm)")},
    )


def _notes(result: Fig10Result) -> tuple[str, ...]:
    a, t = result.actuator, result.tracker
    b = result.budget
    return (
        f"Drive: BLDC {a.rated_torque_nm * 1e3:g} mN·m rated, reduction {a.reduction:g} "
        f"(2 x 625, efficiency {a.efficiency:g}), backlash {a.backlash_deg:g}° at the output, "
        f"encoder {a.encoder_counts_per_turn} counts/motor turn, output stiffness "
        f"{a.position_gain_nm_per_rad:g} N·m/rad. Tracker: {t.noise_rms_mm:g} mm RMS, {t.rate_hz:g} Hz, "
        f"{int(b.meta['n_fiducials'])} fiducials. Gravity -Z, stage axis X horizontal. All of these are "
        "assumptions (the paper gives none): see docs/digital_twin.md.",
        f"Mean FRE {float(b.fre_mm.mean()):.4f} mm, mean TRE at the tip {float(b.tre_tip_mm.mean()):.4f} mm; "
        f"largest joint speed at the end of a settle {float(b.settle_speed_rad_s.max()):.2e} rad/s.",
        "The paper prints no offsets for Fig. 10 (they are annotated in the photographs only).",
    )


def write_tables(
    result: Fig10Result, out: str | Path, ablation: dict[str, Fig10Result] | None = None
) -> list[Path]:
    """Write the tables (Markdown + CSV) into ``out``; returns the files."""
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    tables = [points_table(result), budget_table(result)]
    if ablation:
        tables.append(ablation_table(ablation))
    paths: list[Path] = []
    for table in tables:
        paths += list(write_table(table, folder))
    return paths


def run_file_name(label: str) -> str:
    """``run_<posture>.csv`` for a posture label (``"row 13"`` -> ``run_row_13.csv``)."""
    return "run_" + "_".join(label.split()) + ".csv"


def write_runs(result: Fig10Result, out: str | Path) -> list[Path]:
    """Write each recorded twin run (first trial per posture) as ``out/run_<posture>.csv`` + ``.json``.

    The CSV has a timed trajectory's columns, so ``snakeik view out/run_row_13.csv`` plays it;
    the JSON sidecar says it is a twin run (robot, commanded q, settle error).

    Raises
    ------
    ValueError
        When the experiment was run without ``record_runs=True``.
    """
    runs = result.budget.runs
    if len(runs) != len(result.labels):
        raise ValueError("no twin runs were recorded: run fig10_experiment(..., record_runs=True)")
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    for label, run in zip(result.labels, runs, strict=True):
        meta = {**run.meta, "label": label, "method": result.method, "experiment": "fig10"}
        paths += list(replace(run, meta=meta).to_csv(folder / run_file_name(label)))
    return paths


# ---------------------------------------------------------------------------------- figure
def fig10_figure(result: Fig10Result, out: str | Path, *, render: bool = True) -> tuple[Path, str]:
    """The figure in the spirit of Fig. 10a-d, with the offsets made visible.

    Each posture rendered by MuJoCo (the robot filling its panel), each trial's offset from
    the model tip in mm (magnified about 40 times relative to the picture, with a scale bar),
    the offsets' histogram per posture and the error budget; see
    :mod:`snakeik.paper.experiments.fig10_plot`.

    Parameters
    ----------
    result : Fig10Result
    out : str or Path
        PNG file.
    render : bool
        Try MuJoCo offscreen rendering (EGL, then OSMesa); ``False`` or failure draws the chain
        with matplotlib, and the figure says so.

    Returns
    -------
    path : Path
    note : str
        How the posture panels were made.
    """
    from snakeik.paper.experiments.fig10_plot import fig10_plot

    return fig10_plot(result, out, render=render)


# ---------------------------------------------------------------------------------- main
def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m snakeik.paper.experiments.fig10``: print the error budget."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
    parser.add_argument("--method", choices=("paper", "exact"), default="paper")
    parser.add_argument("--trials", type=_positive_int, default=DEFAULT_TRIALS)
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED)
    args = parser.parse_args(argv)
    res = fig10_experiment(method=args.method, trials=args.trials, seed=args.seed)
    print(to_markdown(budget_table(res)))
    print(f"{args.trials} trials x 4 postures in {res.seconds:.1f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
