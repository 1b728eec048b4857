"""Speed figures of the Python package (docs/performance.md):

* a controller step from Python against the same step in a Rust loop (the
  per-call overhead), for ``control``, ``control_into`` and ``control_many``;
* environment steps per second of ``flatloops/Quadrotor-v0`` and, when the
  ``rotorpy`` package is installed, of RotorPy's Gymnasium environment, both
  with their default settings and a fixed action, in the same run.

    python crates/flatloops-py/examples/benchmark.py
"""

import platform
import time

import numpy as np

import flatloops
import flatloops.gym  # noqa: F401  (registers flatloops/Quadrotor-v0)
from flatloops.controllers import Flatness, Pid


def per_call(f, n):
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(n):
            f()
        best = min(best, (time.perf_counter() - start) / n)
    return best


def env_rate(env, action, seconds=3.0):
    env.reset(seed=0)
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        _, _, terminated, truncated, _ = env.step(action)
        n += 1
        if terminated or truncated:
            env.reset()
    return n / (time.perf_counter() - start)


def main():
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, flatloops {flatloops.__version__}")
    traj = flatloops.Trajectory({"kind": "helix", "center": [0.0, 0.0], "semi_axes": [0.5, 0.5], "period": 8.0,
                                 "phase": 0.0, "climb_rate": 0.0, "start_height": 1.0})
    ref = traj.at(0.3)
    x = flatloops.Plant().initial_state(ref)[:13].copy()
    x[0] += 0.05
    out = np.zeros(4)
    noop = per_call(lambda: None, 200_000)
    print(f"\n{'controller':<12} {'Rust step':>10} {'control':>10} {'into':>10} {'overhead':>10}   (µs per call; overhead = into - Rust)")
    for cls in (Flatness, Pid):
        c = cls()
        rust = min(c.time_rust_step(0.3, x, ref, 200_000) for _ in range(5))
        call = per_call(lambda: c.control(0.3, x, ref), 100_000) - noop
        into = per_call(lambda: c.control_into(0.3, x, ref, out), 100_000) - noop
        print(f"{c.name:<12} {rust * 1e6:10.3f} {call * 1e6:10.3f} {into * 1e6:10.3f} {(into - rust) * 1e6:10.3f}")
    c = Flatness()
    print(f"\ncontrol_many (flatness), µs per state:")
    for n in (1, 10, 100, 1000, 10_000):
        states = np.tile(x, (n, 1))
        reps = max(1, 100_000 // n)
        t = per_call(lambda: c.control_many(0.3, states, ref), reps)
        print(f"  N = {n:>6}: {t / n * 1e6:8.3f}")

    import gymnasium

    ours = gymnasium.make("flatloops/Quadrotor-v0").unwrapped
    hover = ours.action_of(*c.control(0.0, ours.state(), ours.reference())[:2])
    r_ours = env_rate(ours, hover)
    print(f"\nenv steps/s, flatloops/Quadrotor-v0 (defaults: 100 Hz, RK4 at 1 kHz): {r_ours:,.0f}")
    try:
        from rotorpy.learning.quadrotor_environments import QuadrotorEnv as RotorPyEnv
        from importlib.metadata import version
    except ImportError:
        print("rotorpy not installed: no comparison")
        return
    theirs = RotorPyEnv()
    r_theirs = env_rate(theirs, np.zeros(theirs.action_space.shape, dtype=np.float32))
    print(f"env steps/s, RotorPy {version('rotorpy')} QuadrotorEnv (defaults: 100 Hz, cmd_vel): {r_theirs:,.1f}")
    print(f"ratio: {r_ours / r_theirs:,.0f}x")


if __name__ == "__main__":
    main()
