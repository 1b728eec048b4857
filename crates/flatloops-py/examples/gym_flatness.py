"""The flatness controller as the policy of the Gymnasium environment.

    python crates/flatloops-py/examples/gym_flatness.py

Flies one episode of ``flatloops/Quadrotor-v0`` (a Crazyflie hovering at
1 m, 5 s at 100 Hz, from a random offset of up to 10 cm) with the flatness
controller's command as the action, prints its return, then the
environment's steps per second, with this policy and with a fixed action.
"""

import time

import gymnasium
import numpy as np

import flatloops.gym  # noqa: F401  (registers flatloops/Quadrotor-v0)
from flatloops.controllers import Flatness

env = gymnasium.make("flatloops/Quadrotor-v0").unwrapped
ctl = Flatness("crazyflie", period=env.task.period)


def policy() -> np.ndarray:
    thrust, torque, _ = ctl.control(env.task.time, env.state(), env.reference())
    return env.action_of(thrust, torque)


obs, _ = env.reset(seed=0)
ctl.reset()
ret, steps, done = 0.0, 0, False
while not done:
    obs, reward, terminated, truncated, _ = env.step(policy())
    ret += reward
    steps += 1
    done = terminated or truncated
print(f"flatness policy: return {ret:.4f} over {steps} steps, final position error {np.linalg.norm(obs[:3]):.2e} m")


def rate(step_action, seconds=2.0):
    env.reset(seed=1)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(1000):
            _, _, terminated, truncated, _ = env.step(step_action())
            if terminated or truncated:
                env.reset()
        n += 1000
    return n / (time.perf_counter() - start)


hover = env.action_of(*ctl.control(0.0, env.state(), env.reference())[:2])
print(f"env steps per second, flatness policy: {rate(policy):,.0f}")
print(f"env steps per second, fixed action:    {rate(lambda: hover):,.0f}")
