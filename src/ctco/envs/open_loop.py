"""The executor's fast path: a whole open-loop segment in one call to MuJoCo.

An open-loop option knows all of its base-step actions before it starts, so the physics of the
whole segment can run in one call to ``mujoco.rollout`` (a C loop over ``mj_step``) instead of
one Python ``env.step`` per base step. The task's reward and observation code then runs once on
the recorded trajectory, vectorized with numpy.

Exactness: with the same start state, warm start and controls, ``mujoco.rollout`` computes the
same states as dm_control's ``Physics.step`` (which splits each step into ``mj_step2`` and
``mj_step1`` but does the same arithmetic); the tests compare the two paths on every task that
has a fast path. Sensor values of the state after a physics step are the position- and
velocity-stage sensors MuJoCo computes at the start of the next step, so the rollout's
``sensordata`` row ``j + 1`` belongs to the state after step ``j``; the last one comes from
``mj_step1`` on the final state, which is also what dm_control leaves behind.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control.rl.control import PhysicsError
from mujoco import rollout
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS
_INVALID_STATE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQACC,
)
_INVALID_STATE_INDICES = np.array([int(w) for w in _INVALID_STATE_WARNINGS])


@dataclass(frozen=True)
class Trajectory:
    """The states after each base step of a segment: row ``t`` is the state after step ``t``.

    Attributes:
        qpos, qvel: joint positions ``(k, nq)`` and velocities ``(k, nv)``.
        ctrl: the control applied during each base step ``(k, nu)``.
        sensordata: the position- and velocity-stage sensors of each state ``(k, nsensordata)``.
    """

    qpos: FloatArray
    qvel: FloatArray
    ctrl: FloatArray
    sensordata: FloatArray


RewardRates = Callable[[Trajectory], FloatArray]
"""The task's reward rate after each base step of a trajectory, shape ``(k,)``."""

RewardRate = Callable[[], float]
"""The task's reward rate of the physics' current state (bound to its physics)."""

StateObservation = Callable[[], FloatArray]
"""The task's flat observation of the physics' current state (bound to its physics)."""


class OpenLoopPhysics:
    """Runs base steps of ``n_sub_steps`` physics steps each on ``model``/``data`` in one call.

    ``data`` ends in the state after the last step, with its position- and velocity-dependent
    quantities up to date, exactly as dm_control's ``Physics.step`` leaves it.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, n_sub_steps: int) -> None:
        self.model, self.data, self.n_sub_steps = model, data, n_sub_steps
        self._rollout = rollout.Rollout(nthread=0)  # on the calling thread, no pool
        self._start = np.empty((1, mujoco.mj_stateSize(model, _STATE)))
        self._warmstart = np.empty((1, model.nv))
        self._warning_counts = data.warning.number  # a view of every warning's count
        self._integrates_rk4 = model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
        before_qpos = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME)
        self._qpos = slice(before_qpos, before_qpos + model.nq)
        self._qvel = slice(before_qpos + model.nq, before_qpos + model.nq + model.nv)

    def run(self, actions: FloatArray) -> Trajectory:
        """Applies ``actions`` (``(k, nu)``, already checked and clipped), one per base step."""
        model, data, n = self.model, self.data, self.n_sub_steps
        k = actions.shape[0]
        mujoco.mj_getState(model, data, self._start[0], _STATE)
        self._warmstart[0] = data.qacc_warmstart
        warnings = self._warnings()
        states = np.empty((1, k * n, self._start.shape[1]))
        sensors = np.empty((1, k * n, model.nsensordata))
        self._rollout.rollout(
            [model],
            [data],
            self._start,
            np.repeat(actions, n, axis=0)[None],
            nstep=k * n,
            initial_warmstart=self._warmstart,
            state=states,
            sensordata=sensors,
            skip_checks=True,
        )
        mujoco.mj_step1(model, data)
        if (self._warnings() > warnings).any() or not np.isfinite(states).all():
            raise PhysicsError(
                "the physics diverged during an open-loop segment (MuJoCo warned of an "
                "invalid position, velocity or acceleration)"
            )
        after = states[0, n - 1 :: n]
        sensor_after = np.empty((k, model.nsensordata))
        sensor_after[:-1] = sensors[0, n::n]
        sensor_after[-1] = data.sensordata
        return Trajectory(
            qpos=after[:, self._qpos],
            qvel=after[:, self._qvel],
            ctrl=actions,
            sensordata=sensor_after,
        )

    def step(self, action: FloatArray) -> None:
        """One base step of ``action`` (already checked and clipped): the MuJoCo calls of
        dm_control's ``Physics.step`` (its legacy step: ``mj_step2``, ``mj_step`` for the other
        physics steps, ``mj_step1``; RK4 ``mj_step`` then ``mj_step1``), without its Python
        wrappers; like it, raises `PhysicsError` if MuJoCo raised any new warning."""
        model, data, n = self.model, self.data, self.n_sub_steps
        data.ctrl[:] = action
        before = self._warning_counts.copy()
        if self._integrates_rk4:
            mujoco.mj_step(model, data, n)
        else:
            mujoco.mj_step2(model, data)
            if n > 1:
                mujoco.mj_step(model, data, n - 1)
        mujoco.mj_step1(model, data)
        if (self._warning_counts > before).any():
            raise PhysicsError(
                "the physics became invalid during a base step (MuJoCo warned: "
                f"{self._new_warning_names(before)})"
            )

    def _new_warning_names(self, before: NDArray[np.int64]) -> str:
        names = list(mujoco.mjtWarning.__members__)
        return ", ".join(
            n for n, new in zip(names, self._warning_counts > before, strict=False) if new
        )

    def _warnings(self) -> NDArray[np.int64]:
        return self._warning_counts[_INVALID_STATE_INDICES]


class AffinePoints:
    """World positions of model points that move affinely with ``qpos``, for whole trajectories.

    Bodies, geoms and sites whose chain to the world holds only slide joints (the point masses,
    the ball and the cup) are at ``b + J qpos``. ``J`` and ``b`` come from MuJoCo's own
    kinematics at ``qpos = 0`` and at the unit vectors, and are checked at random positions.

    Args:
        model: the MuJoCo model.
        points: ``(kind, name)`` pairs with kind ``"body"``, ``"geom"`` or ``"site"``.
    """

    _KINDS = {  # noqa: RUF012  (a fixed table)
        "body": (mujoco.mjtObj.mjOBJ_BODY, "xpos"),
        "geom": (mujoco.mjtObj.mjOBJ_GEOM, "geom_xpos"),
        "site": (mujoco.mjtObj.mjOBJ_SITE, "site_xpos"),
    }

    def __init__(self, model: mujoco.MjModel, points: Sequence[tuple[str, str]]) -> None:
        self.model = model
        self._ids = [self._lookup(kind, name) for kind, name in points]
        self._scratch = mujoco.MjData(model)
        self.offset = self._positions(np.zeros(model.nq))
        self.jacobian = np.stack(
            [self._positions(e) - self.offset for e in np.eye(model.nq)], axis=-1
        )  # (points, 3, nq)
        for q in np.random.default_rng(0).uniform(-1.0, 1.0, size=(3, model.nq)):
            if not np.allclose(self(q[None])[0], self._positions(q), atol=1e-12):
                raise ValueError(f"the points {list(points)} do not move affinely with qpos")

    def __call__(self, qpos: FloatArray) -> FloatArray:
        """Positions ``(k, points, 3)`` for joint positions ``(k, nq)``."""
        return self.offset + np.einsum("pdj,kj->kpd", self.jacobian, qpos)

    def _lookup(self, kind: str, name: str) -> tuple[str, int]:
        obj, field = self._KINDS[kind]
        index = mujoco.mj_name2id(self.model, obj, name)
        if index < 0:
            raise ValueError(f"the model has no {kind} named {name!r}")
        return field, index

    def _positions(self, qpos: FloatArray) -> FloatArray:
        self._scratch.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self._scratch)
        return np.stack([getattr(self._scratch, f)[i].copy() for f, i in self._ids])
