"""The MuJoCo digital twin: the MJCF export of a robot, real drives, gravity, a settle loop.

What :class:`Twin` does to the model ``Robot.to_mjcf`` writes (edited as an ``MjSpec``, the
exported file itself is left as the interop code writes it):

* **gravity** set to ``gravity_mm_s2`` (default -Z: the insertion stage's X axis horizontal);
* **the insertion stage is held** where ``robot.insertion`` puts it: its slide joint is removed
  and ``base_link`` placed at the pose the joint gave it (the experiment never moves the stage);
* **the drives**: the exported position actuators are replaced by torque motors driven by a
  discrete-time PD loop written here (:meth:`Twin.settle`), because MuJoCo's position
  actuator cannot see a quantised encoder.  Per control period (default 1 ms, a cRIO-class
  loop) the loop reads the motor angle through the encoder
  (:meth:`~snakeik.model.actuator.ActuatorModel.quantise`: whole motor counts), and applies
  ``tau = clip(K (q_cmd - q_enc) - D qd, +-effort_limit)`` with the output-side gains of the
  :class:`~snakeik.model.actuator.ActuatorModel` (motor-side PD reflected through the reduction;
  the drive's velocity estimate is taken as exact).  The rotor's reflected inertia is the
  joint's ``armature``; the joint's own damping is set to 0 (the PD's D term is the damping);
* **backlash** (when ``actuator.backlash_deg > 0``): a second, passive hinge ``backlash<k>`` on
  the same axis as ``joint<k>``, free inside ``±backlash/2`` (limited range, MuJoCo's soft
  joint limit as the gear flank), with a small viscous damping standing for lubricant.  The
  motor drives ``joint<k>``; the link's angle is ``joint<k> + backlash<k>``.  Under a gravity
  torque the link falls against a flank; where there is none (a vertical joint axis) it stays
  wherever the last motion left it: the *backlash phase* passed to :meth:`Twin.settle`.

Units at the interface are snakeik's (mm, rad); MuJoCo works in SI inside.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from snakeik.dynamics.rnea import STANDARD_GRAVITY_MM_S2
from snakeik.model.actuator import ActuatorModel
from snakeik.model.mass import MassModel
from snakeik.model.robot import Robot
from snakeik.model.validate import as_float_array, as_joints, check_finite, check_positive
from snakeik.sim.runs import TwinRun

__all__ = ["MAX_SETTLE_STEPS", "SettleResult", "Twin", "import_mujoco"]

Array = NDArray[np.float64]

_MM_PER_M = 1000.0

#: Most control periods one :meth:`Twin.settle` runs (1000 s of simulated time at the default 1 ms);
#: a longer ``duration_s`` is refused (``ValueError``) rather than running for hours.
MAX_SETTLE_STEPS = 1_000_000

#: Viscous damping of a backlash hinge, N·m·s/rad (lubricated gear flanks; small against the drive).
BACKLASH_DAMPING_NM_S_PER_RAD = 1e-3


def import_mujoco() -> Any:
    """``import mujoco``, or a ``ModuleNotFoundError`` naming the extra to install."""
    try:
        import mujoco
    except ModuleNotFoundError:
        raise ModuleNotFoundError(
            "the digital twin needs MuJoCo: pip install 'snakeik[sim]'", name="mujoco"
        ) from None
    return mujoco


@dataclass(frozen=True)
class SettleResult:
    """Where the twin came to rest.

    Attributes
    ----------
    tip_mm : ndarray, shape (3,)
        Tip site position, world frame, mm.
    q_motor : ndarray, shape (n,)
        Gear-output angles (``joint<k>``), rad.
    q_backlash : ndarray, shape (n,)
        Backlash hinge angles (zeros without backlash), rad.
    q_link : ndarray, shape (n,)
        Link angles ``q_motor + q_backlash``, rad.
    torque_nm : ndarray, shape (n,)
        Last motor torque command (output side), N·m.
    speed_rad_s : float
        Largest joint speed at the end (a settled twin is near 0).
    time_s : float
        Simulated time.
    run : TwinRun or None
        The recorded trajectory (only when :meth:`Twin.settle` was given ``record_every_s``).
    """

    tip_mm: Array
    q_motor: Array
    q_backlash: Array
    q_link: Array
    torque_nm: Array
    speed_rad_s: float
    time_s: float
    run: TwinRun | None = None


def _slice(index: NDArray[np.int_]) -> slice | NDArray[np.int_]:
    """``index`` as a slice when it is an arithmetic progression (cheaper to index with)."""
    if index.size == 0:
        return index
    if index.size == 1:
        return slice(int(index[0]), int(index[0]) + 1)
    steps = np.diff(index)
    if steps[0] > 0 and np.all(steps == steps[0]):
        return slice(int(index[0]), int(index[-1]) + 1, int(steps[0]))
    return index


class Twin:
    """A robot's MJCF export in MuJoCo with the drive, backlash and gravity models.

    Parameters
    ----------
    robot : Robot
        The chain (its ``base`` and ``insertion`` place it in the world).
    actuator : ActuatorModel, optional
        The drive of every revolute joint (default :meth:`ActuatorModel.default`).
    mass : MassModel, optional
        Mass model (default ``MassModel()``).
    gravity_mm_s2 : array_like, shape (3,)
        Gravity in world coordinates, mm/s² (default -Z; zeros for none).
    timestep_s : float
        Physics step, s (default 0.5 ms: 2 steps per control period).
    control_period_s : float
        Period of the PD loop, s (default 1 ms; a whole number of physics steps).

    Attributes
    ----------
    model, data : mujoco.MjModel, mujoco.MjData
    xml : str
        The edited model as MJCF (what was compiled).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        actuator: ActuatorModel | None = None,
        mass: MassModel | None = None,
        gravity_mm_s2: ArrayLike = STANDARD_GRAVITY_MM_S2,
        timestep_s: float = 5e-4,
        control_period_s: float = 1e-3,
    ) -> None:
        if not isinstance(robot, Robot):
            raise TypeError(f"robot must be a snakeik.Robot, got {type(robot).__name__}")
        act = ActuatorModel.default() if actuator is None else actuator
        if not isinstance(act, ActuatorModel):
            raise TypeError(f"actuator must be an ActuatorModel or None, got {type(act).__name__}")
        g = as_float_array(gravity_mm_s2, "gravity_mm_s2")
        if g.shape != (3,):
            raise ValueError(f"gravity_mm_s2 must be a 3-vector (mm/s²), got shape {g.shape}")
        check_finite(g, "gravity_mm_s2", last_axis=False)
        dt = check_positive(timestep_s, "timestep_s")
        period = check_positive(control_period_s, "control_period_s")
        substeps = round(period / dt)
        if substeps < 1 or abs(substeps * dt - period) > 1e-9 * period:
            raise ValueError(f"control_period_s ({period}) must be a whole number of timestep_s ({dt}) steps")
        self.mujoco = import_mujoco()
        self.robot = robot
        self.actuator = act
        self.mass = MassModel() if mass is None else mass
        self.gravity_mm_s2 = g
        self.substeps = int(substeps)
        self.control_period_s = period
        spec = self._edited_spec(robot, act, self.mass, g, dt)
        self.model = spec.compile()
        self.xml: str = spec.to_xml()
        self.data = self.mujoco.MjData(self.model)
        self._index()

    # ------------------------------------------------------------------ building
    def _edited_spec(self, robot: Robot, act: ActuatorModel, mass: MassModel, g: Array, dt: float) -> Any:
        mj = self.mujoco
        from snakeik.model.mjcf import to_mjcf

        xml = to_mjcf(robot, mass=mass, actuator=act, gravity=True)
        spec = mj.MjSpec.from_string(xml)
        spec.option.gravity = g / _MM_PER_M
        spec.option.timestep = dt
        spec.option.integrator = mj.mjtIntegrator.mjINT_IMPLICITFAST
        for a in list(spec.actuators):
            spec.delete(a)
        self._hold_insertion(spec, robot, xml)
        for k in range(1, robot.n + 1):
            joint = spec.joint(f"joint{k}")
            if joint is None:
                raise ValueError(f"the MJCF export has no joint 'joint{k}'")
            joint.damping = np.zeros_like(np.atleast_1d(np.asarray(joint.damping, dtype=float)))
            joint.frictionloss = 0.0
            joint.armature = act.reflected_inertia_kg_m2
            if act.backlash_deg > 0.0:
                half = 0.5 * act.backlash_rad
                slop = joint.parent.add_joint()
                slop.name = f"backlash{k}"
                slop.type = mj.mjtJoint.mjJNT_HINGE
                slop.axis = np.array(joint.axis, dtype=float)
                slop.pos = np.array(joint.pos, dtype=float)
                slop.limited = mj.mjtLimited.mjLIMITED_TRUE
                slop.range = np.array([-half, half])
                damping = np.zeros_like(np.atleast_1d(np.asarray(slop.damping, dtype=float)))
                damping[0] = BACKLASH_DAMPING_NM_S_PER_RAD  # the linear (viscous) coefficient
                slop.damping = damping
                slop.armature = 0.0
                # a hard flank: the stiffest soft limit the step allows (time constant 2 dt, MuJoCo's
                # floor) and impedance near 1, so the penetration under load stays far below the backlash
                slop.solref_limit = np.array([2.0 * dt, 1.0])
                slop.solimp_limit = np.array([0.99, 0.9999, 1e-4, 0.5, 2.0])
            motor = spec.add_actuator()
            motor.name = f"motor{k}"
            motor.target = f"joint{k}"
            motor.trntype = mj.mjtTrn.mjTRN_JOINT
            motor.set_to_motor()
            motor.ctrllimited = mj.mjtLimited.mjLIMITED_TRUE
            motor.ctrlrange = np.array([-act.effort_limit_nm, act.effort_limit_nm])
        return spec

    def _hold_insertion(self, spec: Any, robot: Robot, xml: str) -> None:
        """Remove the ``insertion`` slide and put its body where ``robot.insertion`` had it."""
        mj = self.mujoco
        joint = spec.joint("insertion")
        if joint is None:
            return
        body_name = joint.parent.name
        ref = mj.MjModel.from_xml_string(xml)
        d = mj.MjData(ref)
        jid = mj.mj_name2id(ref, mj.mjtObj.mjOBJ_JOINT, "insertion")
        d.qpos[ref.jnt_qposadr[jid]] = robot.insertion / _MM_PER_M
        mj.mj_kinematics(ref, d)
        bid = mj.mj_name2id(ref, mj.mjtObj.mjOBJ_BODY, body_name)
        pid = ref.body_parentid[bid]
        r_parent = d.xmat[pid].reshape(3, 3)
        body = spec.body(body_name)
        body.pos = r_parent.T @ (d.xpos[bid] - d.xpos[pid])
        rel = r_parent.T @ d.xmat[bid].reshape(3, 3)
        quat = np.empty(4)
        mj.mju_mat2Quat(quat, rel.ravel())
        body.quat = quat
        spec.delete(joint)

    def _index(self) -> None:
        mj, m = self.mujoco, self.model
        n = self.robot.n

        def jid(name: str) -> int:
            return int(mj.mj_name2id(m, mj.mjtObj.mjOBJ_JOINT, name))

        ids = [jid(f"joint{k}") for k in range(1, n + 1)]
        self._qpos_motor = np.array([m.jnt_qposadr[i] for i in ids])
        self._dof_motor = np.array([m.jnt_dofadr[i] for i in ids])
        slop = [jid(f"backlash{k}") for k in range(1, n + 1)] if self.actuator.backlash_deg > 0 else []
        self._qpos_slop = np.array([m.jnt_qposadr[i] for i in slop], dtype=int)
        self._dof_slop = np.array([m.jnt_dofadr[i] for i in slop], dtype=int)
        self._site_tip = int(mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, "tip"))
        if self._site_tip < 0:
            raise ValueError("the MJCF export has no site 'tip'")
        self._act = np.array(
            [mj.mj_name2id(m, mj.mjtObj.mjOBJ_ACTUATOR, f"motor{k}") for k in range(1, n + 1)]
        )

    # ------------------------------------------------------------------ kinematics
    @property
    def has_backlash(self) -> bool:
        """Whether the model has backlash hinges."""
        return self._qpos_slop.size > 0

    def qpos(self, q: ArrayLike, backlash: ArrayLike | None = None) -> Array:
        """Full MuJoCo position vectors for joint angles ``(..., n)`` (backlash hinges at ``backlash``, rad).

        Parameters
        ----------
        q : array_like, shape (..., n)
            Joint angles, rad.
        backlash : array_like, shape (..., n), optional
            Backlash hinge angles, rad (default 0; ignored without backlash).

        Returns
        -------
        ndarray, shape (..., nq)
        """
        qa = as_joints(q, self.robot.n, "q")
        out = np.broadcast_to(
            np.asarray(self.model.qpos0, dtype=float), (*qa.shape[:-1], self.model.nq)
        ).copy()
        out[..., self._qpos_motor] = qa
        if self.has_backlash and backlash is not None:
            out[..., self._qpos_slop] = as_joints(backlash, self.robot.n, "backlash")
        return out

    def tip_mm(self) -> Array:
        """Current tip site position (after the last step or kinematics call), mm."""
        return np.array(self.data.site_xpos[self._site_tip]) * _MM_PER_M

    def set_state(self, q: ArrayLike, backlash: ArrayLike | None = None) -> None:
        """Put the joints at ``q`` (rad), backlash hinges at ``backlash`` (rad), at rest."""
        qa = as_joints(q, self.robot.n, "q")
        if qa.ndim != 1:
            raise ValueError(f"q must be one configuration (n,), got shape {qa.shape}")
        d = self.data
        self.mujoco.mj_resetData(self.model, d)
        d.qpos[self._qpos_motor] = qa
        if self.has_backlash:
            d.qpos[self._qpos_slop] = (
                0.0 if backlash is None else as_joints(backlash, self.robot.n, "backlash")
            )
        self.mujoco.mj_forward(self.model, d)

    def tips_mm(self, q: ArrayLike) -> Array:
        """Tip positions of configurations ``(..., n)`` by MuJoCo's kinematics (backlash at 0), mm."""
        qa = as_joints(q, self.robot.n, "q")
        flat = qa.reshape(-1, self.robot.n)
        out = np.empty((flat.shape[0], 3))
        mj, m, d = self.mujoco, self.model, self.data
        mj.mj_resetData(m, d)
        for i, row in enumerate(flat):
            d.qpos[self._qpos_motor] = row
            mj.mj_kinematics(m, d)
            out[i] = d.site_xpos[self._site_tip]
        return out.reshape(*qa.shape[:-1], 3) * _MM_PER_M

    def bias_torques(self, q: ArrayLike, qd: ArrayLike | None = None) -> Array:
        """MuJoCo's ``qfrc_bias`` on the drive joints at ``(q, qd)`` (gravity + Coriolis), N·m, (..., n)."""
        qa = as_joints(q, self.robot.n, "q")
        flat = qa.reshape(-1, self.robot.n)
        vel = (
            np.zeros_like(flat)
            if qd is None
            else np.broadcast_to(as_joints(qd, self.robot.n, "qd"), qa.shape)
        )
        vel = np.asarray(vel).reshape(-1, self.robot.n)
        out = np.empty_like(flat)
        mj, m, d = self.mujoco, self.model, self.data
        mj.mj_resetData(m, d)
        for i, row in enumerate(flat):
            d.qpos[self._qpos_motor] = row
            d.qvel[self._dof_motor] = vel[i]
            mj.mj_forward(m, d)
            out[i] = d.qfrc_bias[self._dof_motor]
        return out.reshape(qa.shape)

    def inverse_torques(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> Array:
        """MuJoCo's ``mj_rne`` on the drive joints (``M qdd + bias``, armature excluded), N·m, ``(m, n)``."""
        n = self.robot.n
        qa = as_joints(q, n, "q").reshape(-1, n)
        va = as_joints(qd, n, "qd").reshape(-1, n)
        aa = as_joints(qdd, n, "qdd").reshape(-1, n)
        out = np.empty_like(qa)
        mj, m, d = self.mujoco, self.model, self.data
        res = np.zeros(m.nv)
        mj.mj_resetData(m, d)
        for i in range(qa.shape[0]):
            d.qpos[self._qpos_motor] = qa[i]
            d.qvel[self._dof_motor] = va[i]
            mj.mj_forward(m, d)  # overwrites qacc: set it afterwards
            d.qacc[:] = 0.0
            d.qacc[self._dof_motor] = aa[i]
            mj.mj_rne(m, d, 1, res)
            out[i] = res[self._dof_motor]
        return out

    # ------------------------------------------------------------------ settling
    def settle(
        self,
        q_cmd: ArrayLike,
        *,
        q_start: ArrayLike | None = None,
        backlash_phase: ArrayLike | None = None,
        duration_s: float = 0.5,
        record_every_s: float | None = None,
        run_meta: dict[str, object] | None = None,
    ) -> SettleResult:
        """Command ``q_cmd`` and run the PD loop for ``duration_s``.

        Parameters
        ----------
        q_cmd : array_like, shape (n,)
            Commanded output angles (the IK answer), rad.
        q_start : array_like, shape (n,), optional
            Starting joint angles, at rest (default ``q_cmd``: the drive arrives at the
            command and the twin then settles under load).
        backlash_phase : array_like, shape (n,), optional
            Where in the backlash each link starts, -1 (one flank) .. 1 (the other);
            default 0 (centred).  Ignored without backlash.
        duration_s : float
            Simulated time, s.
        record_every_s : float, optional
            Record the run (:class:`~snakeik.sim.runs.TwinRun` in ``SettleResult.run``): a
            sample at t = 0, then every this many seconds of simulated time (rounded to whole
            control periods, at least one), and the final state.  Default ``None``: no record
            (recording does not change the simulation; it only reads the state).
        run_meta : dict, optional
            Extras stored in the run's sidecar (posture label, trial, ...).

        Returns
        -------
        SettleResult
        """
        n = self.robot.n
        qc = as_joints(q_cmd, n, "q_cmd")
        if qc.ndim != 1:
            raise ValueError(f"q_cmd must be one configuration (n,), got shape {qc.shape}")
        q0 = qc if q_start is None else as_joints(q_start, n, "q_start")
        phase = np.zeros(n) if backlash_phase is None else as_joints(backlash_phase, n, "backlash_phase")
        if np.any(np.abs(phase) > 1.0):
            raise ValueError(f"backlash_phase must lie in [-1, 1], got {phase.tolist()}")
        steps = max(1, math.ceil(check_positive(duration_s, "duration_s") / self.control_period_s))
        if steps > MAX_SETTLE_STEPS:
            raise ValueError(
                f"duration_s={duration_s:g} s is {steps} control periods, more than "
                f"MAX_SETTLE_STEPS = {MAX_SETTLE_STEPS}"
            )
        every = 0
        if record_every_s is not None:
            every = max(1, round(check_positive(record_every_s, "record_every_s") / self.control_period_s))
        if run_meta is not None and not isinstance(run_meta, dict):
            raise TypeError(f"run_meta must be a dict or None, got {type(run_meta).__name__}")
        self.set_state(q0, phase * 0.5 * self.actuator.backlash_rad)
        mj, m, d = self.mujoco, self.model, self.data
        act = self.actuator
        kp, kd, lim = act.position_gain_nm_per_rad, act.damping_nm_s_per_rad, act.effort_limit_nm
        res = act.output_resolution_rad
        qpos, qvel, ctrl = d.qpos, d.qvel, d.ctrl
        ia, iq, iv, sub = _slice(self._act), _slice(self._qpos_motor), _slice(self._dof_motor), self.substeps
        tau = np.zeros(n)
        inv_res = 1.0 / res if res > 0.0 else 0.0
        step = mj.mj_step
        samples: list[Array] = []
        if every:
            samples.append(self._sample())
        for k in range(steps):  # the discrete-time drive loop (hot: kept to a few numpy calls)
            q = qpos[iq]
            if inv_res:
                q = np.rint(q * inv_res) * res  # the encoder counts whole motor steps
            tau = kp * (qc - q) - kd * qvel[iv]
            np.minimum(np.maximum(tau, -lim, out=tau), lim, out=tau)
            ctrl[ia] = tau
            step(m, d, sub)
            if every and ((k + 1) % every == 0 or k + 1 == steps):
                samples.append(self._sample())  # positions only: the next step recomputes all
        mj.mj_kinematics(m, d)
        q_motor = np.array(qpos[iq])
        q_slop = np.array(qpos[self._qpos_slop]) if self.has_backlash else np.zeros(n)
        speed = float(np.abs(qvel).max()) if m.nv else 0.0
        return SettleResult(
            tip_mm=self.tip_mm(),
            q_motor=q_motor,
            q_backlash=q_slop,
            q_link=q_motor + q_slop,
            torque_nm=np.array(tau),
            speed_rad_s=speed,
            time_s=float(d.time),
            run=self._run(samples, qc, q0, phase, run_meta) if every else None,
        )

    def _sample(self) -> Array:
        """One record row of the current state: ``t, q_link, qd_link, qdd_link, tip`` (rad, mm)."""
        mj, m, d = self.mujoco, self.model, self.data
        mj.mj_kinematics(m, d)
        q = np.array(d.qpos[self._qpos_motor])
        qd = np.array(d.qvel[self._dof_motor])
        qdd = np.array(d.qacc[self._dof_motor])
        if self.has_backlash:  # the link turns by the gear output plus its backlash hinge
            q += d.qpos[self._qpos_slop]
            qd += d.qvel[self._dof_slop]
            qdd += d.qacc[self._dof_slop]
        return np.concatenate([[float(d.time)], q, qd, qdd, self.tip_mm()])

    def _run(
        self, samples: list[Array], q_cmd: Array, q_start: Array, phase: Array, meta: dict[str, object] | None
    ) -> TwinRun:
        n = self.robot.n
        arr = np.vstack(samples)
        return TwinRun(
            robot=self.robot.name,
            t=arr[:, 0],
            q=arr[:, 1 : 1 + n],
            qd=arr[:, 1 + n : 1 + 2 * n],
            qdd=arr[:, 1 + 2 * n : 1 + 3 * n],
            tip=arr[:, 1 + 3 * n :],
            q_cmd=np.array(q_cmd, dtype=float),
            q_start=np.array(q_start, dtype=float),
            backlash_phase=np.array(phase, dtype=float),
            robot_model=self.robot.to_dict(),
            meta=dict(meta or {}),
        )
