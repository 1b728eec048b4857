"""A Gymnasium environment: track a reference with the rigid-body truth plant
on its rotors (the plant every realistic flight of flatloops flies).

``gymnasium.make("flatloops/Quadrotor-v0")`` once this module is imported,
``gymnasium.make("flatloops.gym:flatloops/Quadrotor-v0")`` without importing
it first (Gymnasium imports the module named before the colon), or
``QuadrotorEnv(...)`` directly. Gymnasium releases before 1.0 also register it
through the package's ``gymnasium.envs`` entry point.

Observation, ``Box(-b, b, (18,), float64)``:
    ``[p - p_ref (3) m, v - v_ref (3) m/s, R (9, row-major, body to world), omega (3) rad/s]``,
    clipped to b = (2 max_error, 50 m/s, 1, 100 rad/s).
    With ``sensors``, position, attitude and rates are what the sensors give
    (noise, bias, sample and hold); the velocity is given exactly.

Action, ``Box(-1, 1, (4,), float32)``, normalised:
    ``a[0]`` collective thrust, ``U1 = (a[0] + 1) / 2 * thrust_max`` (four
    rotors at full thrust); ``a[1:4]`` body torques ``a * torque_max``
    (``action="torque"``, the rotors' torque range) or body-rate setpoints
    ``a * rate_max`` (``action="body_rate"``, 10 rad/s, tracked by a
    proportional rate loop). The mixer's rotor limits apply after that.

Reward per step: ``-(|p - p_ref| + 0.1 |v - v_ref| + 0.01 |omega|) * period / 0.01``.
An episode terminates when the position error exceeds ``max_error``, the
vehicle turns upside down or the state is not finite, and is truncated at
``duration``.

Reset: the start of the reference, displaced by a uniform offset of at most
``max_offset`` per axis drawn from the environment's seeded generator, which
also seeds turbulence and sensor noise: the same seed gives the same episode.
"""

from __future__ import annotations

import json
from typing import Any, Mapping, Optional

import gymnasium
import numpy as np
from gymnasium import spaces

from ._flatloops import Task

ENV_ID = "flatloops/Quadrotor-v0"

__all__ = ["ENV_ID", "QuadrotorEnv", "register_envs"]


class QuadrotorEnv(gymnasium.Env):
    """Reference tracking on the rigid-body quadrotor (see the module doc).

    Options: ``vehicle`` ("crazyflie" or "paper"), ``trajectory`` (a path
    dict, default a hover at 1 m), ``yaw`` (a signal dict), ``action``
    ("torque" or "body_rate"), ``duration`` [s], ``period`` (one action,
    [s]), ``step`` (RK4, [s]), ``max_offset`` [m], ``max_error`` [m],
    ``wind`` (a ``flatloops_sim::wind::WindSettings`` dict: ``constant``,
    ``gusts``, ``dryden``), ``sensors`` (a ``SensorSettings`` dict:
    ``position_noise``, ``attitude_noise``, ``rate_noise``, ``rate_hz``, ...),
    ``motor_lag``, ``drag_model``.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        vehicle: str = "crazyflie",
        trajectory: Optional[Mapping[str, Any]] = None,
        yaw: Optional[Mapping[str, Any]] = None,
        action: str = "torque",
        duration: float = 5.0,
        period: float = 0.01,
        step: float = 0.001,
        max_offset: float = 0.1,
        max_error: float = 2.0,
        wind: Optional[Mapping[str, Any]] = None,
        sensors: Optional[Mapping[str, Any]] = None,
        motor_lag: bool = False,
        drag_model: str = "velocity",
        render_mode: Optional[str] = None,
    ) -> None:
        settings: dict = {
            "vehicle": vehicle,
            "action": action,
            "duration": duration,
            "period": period,
            "step": step,
            "max_error": max_error,
            "motor_lag": motor_lag,
            "drag_model": drag_model,
        }
        if trajectory is not None:
            settings["path"] = dict(trajectory)
        if yaw is not None:
            settings["yaw"] = dict(yaw)
        if wind is not None:
            settings["wind"] = dict(wind)
        if sensors is not None:
            settings["sensors"] = dict(sensors)
        if not (np.isfinite(max_offset) and max_offset >= 0):
            from ._flatloops import ScenarioError

            raise ScenarioError(f"max_offset = {max_offset}: allowed a finite number >= 0 m")
        self.task = Task(json.dumps(settings))
        self.max_offset = float(max_offset)
        self.render_mode = render_mode
        bound = self.task.observation_bound()
        self.observation_space = spaces.Box(-bound, bound, shape=(18,), dtype=np.float64)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        offset = self.np_random.uniform(-self.max_offset, self.max_offset, size=3)
        task_seed = int(self.np_random.integers(0, 2**63 - 1))
        obs = self.task.reset(task_seed, [float(o) for o in offset])
        return obs, {"time": self.task.time}

    def step(self, action):
        obs, reward, terminated, truncated = self.task.step(action)
        return obs, reward, terminated, truncated, {"time": self.task.time}

    # For a policy that is a flatloops controller:
    def state(self) -> np.ndarray:
        """The true state (13,): [p, v, q(w, x, y, z), omega]."""
        return self.task.state()

    def reference(self) -> np.ndarray:
        """The reference now, (5, 4)."""
        return self.task.reference()

    def action_of(self, thrust: float, torque) -> np.ndarray:
        """The (torque-mode) action that commands ``thrust`` [N] and ``torque`` [N m]."""
        return self.task.action_of(thrust, torque).astype(np.float32)


def register_envs() -> None:
    """Registers ``flatloops/Quadrotor-v0`` (idempotent)."""
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="flatloops.gym:QuadrotorEnv")


register_envs()
