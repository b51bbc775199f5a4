"""Monte Carlo error budget of a tip measurement: IK, mechanism, tracker and registration terms.

For each posture (an IK target and the joint angles the IK gave for it) and each trial:

1. **IK**: ``ideal = fk(q_ik)``; ``e_ik = ideal - target``.
2. **mechanism**: the :class:`~snakeik.sim.twin.Twin` is commanded ``q_ik``; the drive arrives
   from a random side (start offset uniform in ``±approach_deg`` per joint, the backlash
   hinges at a random phase), settles under gravity with backlash and encoder quantisation;
   ``e_mech = simulated - ideal``.
3. **tracker**: a fresh random tracker pose (unknown to the robot); the tip marker is measured
   with the tracker's noise; mapped back through the *true* pose it gives
   ``e_tracker = T_true^-1(measured) - simulated``.
4. **registration**: the fiducials are measured with the same noise (FLE) and registered by a
   rigid least-squares fit; ``e_reg = T_est(measured) - T_true^-1(measured)``.

The four vectors add up exactly to ``measured_in_robot_frame - target``.  Each term can be
switched off alone (:class:`ErrorSources`), which is how the budget is checked.  Lengths in mm.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik import _progress
from snakeik.dynamics.rnea import STANDARD_GRAVITY_MM_S2
from snakeik.model.actuator import ActuatorModel
from snakeik.model.kinematics import fk
from snakeik.model.mass import MassModel
from snakeik.model.robot import Robot
from snakeik.model.validate import as_float_array, as_joints, check_int, check_positive
from snakeik.sim.registration import RigidTransform, fit_rigid, fre, tre
from snakeik.sim.runs import TwinRun
from snakeik.sim.tracker import TrackerModel, default_fiducials, random_tracker_pose
from snakeik.sim.twin import Twin

__all__ = ["TERMS", "BudgetResult", "ErrorSources", "TermStats", "run_budget", "summary_rows"]

Array = NDArray[np.float64]

#: The error terms, in the order they add up.
TERMS = ("ik", "mechanism", "tracker", "registration")


@dataclass(frozen=True)
class ErrorSources:
    """Which error sources are on (all by default); switch one off to see its share.

    Attributes
    ----------
    backlash, quantisation, gravity : bool
        Mechanism sources: the actuator's backlash, its encoder quantisation, gravity sag.
    tracker_noise : bool
        Noise on the tip marker measurement.
    registration_noise : bool
        Noise on the fiducial measurements (FLE).
    """

    backlash: bool = True
    quantisation: bool = True
    gravity: bool = True
    tracker_noise: bool = True
    registration_noise: bool = True

    def actuator(self, base: ActuatorModel) -> ActuatorModel:
        """``base`` with backlash and/or quantisation removed as switched."""
        return replace(
            base,
            backlash_deg=base.backlash_deg if self.backlash else 0.0,
            encoder_counts_per_turn=base.encoder_counts_per_turn if self.quantisation else 0,
        )


@dataclass(frozen=True)
class TermStats:
    """Statistics of one error term's magnitude over the trials, mm."""

    mean: float
    rms: float
    p95: float
    max: float

    @classmethod
    def of(cls, norms: ArrayLike) -> TermStats:
        """From magnitudes ``(trials,)``, mm."""
        x = np.asarray(norms, dtype=float)
        return cls(
            mean=float(x.mean()),
            rms=float(math.sqrt(float(np.mean(x * x)))),
            p95=float(np.percentile(x, 95)),
            max=float(x.max()),
        )


@dataclass(frozen=True)
class BudgetResult:
    """Per posture and trial: every point and every error vector.

    Attributes
    ----------
    targets : ndarray, shape (p, 3)
        Commanded targets, mm.
    q_ik : ndarray, shape (p, n)
        Joint angles commanded, rad.
    ideal : ndarray, shape (p, 3)
        ``fk(q_ik)``, mm.
    simulated : ndarray, shape (p, t, 3)
        Settled tip in the twin, robot frame, mm.
    measured : ndarray, shape (p, t, 3)
        Tracker measurement mapped into the robot frame by the estimated registration, mm.
    errors : dict of str to ndarray, shape (p, t, 3)
        One vector per term of :data:`TERMS`; they sum to ``measured - targets``.
    fre_mm, tre_tip_mm : ndarray, shape (p, t)
        Fiducial registration error of each trial's registration, and its TRE at the tip.
    settle_speed_rad_s : ndarray, shape (p, t)
        Largest joint speed when the settle ended (settled: near 0).
    sources : ErrorSources
    seed : int
    meta : dict of str to float
    runs : tuple of TwinRun
        The recorded first trial of each posture (empty unless ``run_budget`` was asked to
        record).
    """

    targets: Array
    q_ik: Array
    ideal: Array
    simulated: Array
    measured: Array
    errors: dict[str, Array]
    fre_mm: Array
    tre_tip_mm: Array
    settle_speed_rad_s: Array
    sources: ErrorSources
    seed: int
    meta: dict[str, float] = field(default_factory=dict)
    runs: tuple[TwinRun, ...] = ()

    @property
    def total(self) -> Array:
        """``measured - target``, shape (p, t, 3), mm."""
        return self.measured - self.targets[:, None, :]

    @property
    def offset(self) -> Array:
        """``measured - ideal``: the paper's "error offset" of the real robot from the model, (p, t, 3)."""
        return self.measured - self.ideal[:, None, :]

    def stats(self, posture: int) -> dict[str, TermStats]:
        """Per term (and ``"offset"``, ``"total"``) the statistics of the magnitudes of one posture."""
        out = {k: TermStats.of(np.linalg.norm(v[posture], axis=-1)) for k, v in self.errors.items()}
        out["offset"] = TermStats.of(np.linalg.norm(self.offset[posture], axis=-1))
        out["total"] = TermStats.of(np.linalg.norm(self.total[posture], axis=-1))
        return out


def run_budget(
    robot: Robot,
    targets: ArrayLike,
    q_ik: ArrayLike,
    *,
    trials: int = 200,
    seed: int = 0,
    sources: ErrorSources | None = None,
    actuator: ActuatorModel | None = None,
    mass: MassModel | None = None,
    tracker: TrackerModel | None = None,
    fiducials: ArrayLike | None = None,
    gravity_mm_s2: ArrayLike = STANDARD_GRAVITY_MM_S2,
    approach_deg: float = 0.5,
    settle_s: float = 0.8,
    show_progress: bool | None = None,
    record_every_s: float | None = None,
) -> BudgetResult:
    """Monte Carlo error budget of postures ``q_ik`` aimed at ``targets``.

    Parameters
    ----------
    robot : Robot
        The chain.
    targets : array_like, shape (p, 3)
        Targets, mm.
    q_ik : array_like, shape (p, n)
        The IK's joint angles for each target, rad.
    trials : int
        Monte Carlo trials per posture.
    seed : int
        Seed of every random draw (trials are reproducible).
    sources : ErrorSources, optional
        Which sources are on (default all).
    actuator : ActuatorModel, optional
        Drive (default :meth:`ActuatorModel.default`).
    mass : MassModel, optional
        Mass model (default ``MassModel()``).
    tracker : TrackerModel, optional
        Tracker (default ``TrackerModel()``: 0.25 mm RMS, 60 Hz).
    fiducials : array_like, shape (m, 3), optional
        Fiducials in the robot frame, mm (default :func:`~snakeik.sim.tracker.default_fiducials`).
    gravity_mm_s2 : array_like, shape (3,)
        Gravity, mm/s² (default -Z).
    approach_deg : float
        The drive starts each trial up to this far (uniform, per joint) from the command, deg.
    settle_s : float
        Simulated settling time per trial, s.
    show_progress : bool, optional
        Progress bar (default: on a terminal).
    record_every_s : float, optional
        Record the first trial of each posture (:attr:`BudgetResult.runs`), a sample every this
        many seconds of simulated time.  Default ``None``: nothing is recorded.

    Returns
    -------
    BudgetResult
    """
    src = ErrorSources() if sources is None else sources
    tg = as_float_array(targets, "targets")
    if tg.ndim != 2 or tg.shape[1] != 3:
        raise ValueError(f"targets must have shape (p, 3) in mm, got {tg.shape}")
    qs = as_joints(q_ik, robot.n, "q_ik")
    if qs.shape != (tg.shape[0], robot.n):
        raise ValueError(f"q_ik must have shape ({tg.shape[0]}, {robot.n}), got {qs.shape}")
    nt = check_int(trials, "trials", minimum=1, maximum=1_000_000)
    seed = check_int(seed, "seed", minimum=0)
    approach = math.radians(check_positive(approach_deg, "approach_deg", allow_zero=True))
    act = src.actuator(ActuatorModel.default() if actuator is None else actuator)
    trk = TrackerModel() if tracker is None else tracker
    fid = default_fiducials() if fiducials is None else as_float_array(fiducials, "fiducials")
    g = as_float_array(gravity_mm_s2, "gravity_mm_s2") if src.gravity else np.zeros(3)
    twin = Twin(robot, actuator=act, mass=mass, gravity_mm_s2=g)

    p = tg.shape[0]
    ideal = fk(robot, qs)
    simulated = np.empty((p, nt, 3))
    speeds = np.empty((p, nt))
    rng_mech = np.random.default_rng([seed, 1])
    disable = None if show_progress is None else not show_progress
    runs: list[TwinRun] = []
    bar = _progress.progress(total=p * nt, desc="twin trials", disable=disable)
    for i in range(p):
        for t in range(nt):
            start = qs[i] + rng_mech.uniform(-approach, approach, robot.n)
            phase = rng_mech.uniform(-1.0, 1.0, robot.n)
            record = record_every_s if t == 0 else None
            res = twin.settle(
                qs[i],
                q_start=start,
                backlash_phase=phase,
                duration_s=settle_s,
                record_every_s=record,
                run_meta={"posture": i, "trial": 0, "target_mm": tg[i].tolist(), "seed": seed},
            )
            if res.run is not None:
                runs.append(res.run)
            simulated[i, t] = res.tip_mm
            speeds[i, t] = res.speed_rad_s
            bar.update(1)
    bar.close()

    measured, errors, fre_mm, tre_tip = _measure(simulated, fid, trk, src, seed)
    errors = {
        "ik": np.broadcast_to(ideal - tg, (nt, p, 3)).swapaxes(0, 1).copy(),
        "mechanism": simulated - ideal[:, None, :],
        **errors,
    }
    return BudgetResult(
        targets=tg,
        q_ik=qs,
        ideal=ideal,
        simulated=simulated,
        measured=measured,
        errors=errors,
        fre_mm=fre_mm,
        tre_tip_mm=tre_tip,
        settle_speed_rad_s=speeds,
        sources=src,
        seed=seed,
        meta={
            "settle_s": float(settle_s),
            "approach_deg": float(approach_deg),
            "fle_rms_mm": trk.measurement_rms_mm,
            "n_fiducials": float(fid.shape[0]),
        },
        runs=tuple(runs),
    )


def _measure(
    simulated: Array, fid: Array, trk: TrackerModel, src: ErrorSources, seed: int
) -> tuple[Array, dict[str, Array], Array, Array]:
    """Tracker and registration for every trial (vectorised over trials)."""
    p, nt, _ = simulated.shape
    rng = np.random.default_rng([seed, 2])
    poses = [random_tracker_pose(rng) for _ in range(p * nt)]
    rot = np.stack([x.rotation for x in poses]).reshape(p, nt, 3, 3)
    trans = np.stack([x.translation for x in poses]).reshape(p, nt, 3)
    truth = RigidTransform(rot, trans)  # robot -> tracker
    inv = truth.inverse()
    zero = TrackerModel(noise_rms_mm=0.0, rate_hz=trk.rate_hz, frames=trk.frames)
    fid_trk = truth.apply(np.broadcast_to(fid, (p, nt, *fid.shape)))
    fid_meas = (trk if src.registration_noise else zero).measure(fid_trk, np.random.default_rng([seed, 3]))
    estimate = fit_rigid(fid_meas, np.broadcast_to(fid, fid_meas.shape))  # tracker -> robot
    tip_trk = truth.apply(simulated[:, :, None, :])[:, :, 0, :]
    tip_meas = (trk if src.tracker_noise else zero).measure(tip_trk, np.random.default_rng([seed, 4]))
    via_truth = inv.apply(tip_meas[:, :, None, :])[:, :, 0, :]
    measured = estimate.apply(tip_meas[:, :, None, :])[:, :, 0, :]
    fre_mm = fre(estimate, fid_meas, np.broadcast_to(fid, fid_meas.shape))
    tre_tip = tre(estimate, inv, tip_meas[:, :, None, :])[:, :, 0]
    errors = {"tracker": via_truth - simulated, "registration": measured - via_truth}
    return measured, errors, fre_mm, tre_tip


def summary_rows(result: BudgetResult, labels: Sequence[str]) -> list[dict[str, float | str]]:
    """One flat dict per posture: label and mean/RMS/p95 of every term (for tables)."""
    rows: list[dict[str, float | str]] = []
    for i, label in enumerate(labels):
        row: dict[str, float | str] = {"posture": label}
        for k, s in result.stats(i).items():
            row[f"{k}_mean"], row[f"{k}_rms"], row[f"{k}_p95"] = s.mean, s.rms, s.p95
        rows.append(row)
    return rows
