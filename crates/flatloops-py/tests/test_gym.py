"""The Gymnasium environment: registered, check_env clean, seeded, and the
flatness controller as a policy tracks its reference through it."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import flatloops  # noqa: E402
from flatloops.controllers import Flatness  # noqa: E402
from flatloops.gym import ENV_ID, QuadrotorEnv  # noqa: E402

HELIX = {"kind": "helix", "center": [0.0, 0.0], "semi_axes": [0.5, 0.5], "period": 8.0,
         "phase": 0.0, "climb_rate": 0.0, "start_height": 1.0}


@pytest.mark.parametrize(
    "kwargs",
    [
        {},
        {"action": "body_rate"},
        {"vehicle": "paper", "trajectory": HELIX},
        {"wind": {"constant": [1.0, 0.0, 0.0]}, "sensors": {"position_noise": [0.01, 0.01, 0.01]}},
    ],
)
def test_check_env_is_clean(kwargs):
    with __import__("warnings").catch_warnings():
        __import__("warnings").simplefilter("error")
        check_env(QuadrotorEnv(**kwargs), skip_render_check=True)


def test_registered_and_made_by_id():
    assert gymnasium.make("flatloops.gym:" + ENV_ID).spec.id == ENV_ID
    env = gymnasium.make(ENV_ID)
    obs, info = env.reset(seed=0)
    assert obs.shape == (18,) and env.action_space.shape == (4,)
    assert env.observation_space.contains(obs)


def test_the_same_seed_gives_the_same_episode():
    env = QuadrotorEnv(sensors={"position_noise": [0.02, 0.02, 0.02]}, wind={"dryden": {"altitude": 10.0, "w20": 7.7, "airspeed": 3.0}})
    def episode(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(20):
            out.append(env.step(np.zeros(4, dtype=np.float32))[0])
        return np.array(out)
    assert np.array_equal(episode(1), episode(1))
    assert not np.array_equal(episode(1), episode(2))


def test_bad_options_raise_scenario_error():
    with pytest.raises(flatloops.ScenarioError) as e:
        QuadrotorEnv(period=0.0015)
    assert e.value.field == "period"
    with pytest.raises(flatloops.ScenarioError):
        QuadrotorEnv(action="thrust_only")
    with pytest.raises(flatloops.ScenarioError):
        QuadrotorEnv(sensors={"position_nois": [0.0, 0.0, 0.0]})


def test_the_flatness_controller_as_the_policy_tracks_a_helix():
    env = QuadrotorEnv(trajectory=HELIX, period=0.001, duration=4.0)
    ctl = Flatness("crazyflie", period=0.001)
    obs, _ = env.reset(seed=3)
    total, steps = 0.0, 0
    while True:
        thrust, torque, _ = ctl.control(env.task.time, env.state(), env.reference())
        obs, reward, terminated, truncated, _ = env.step(env.action_of(thrust, torque))
        total += reward
        steps += 1
        assert not terminated
        if truncated:
            break
    assert steps == 4000
    assert np.linalg.norm(obs[:3]) < 0.02
    # Zero torque and no thrust does far worse.
    env.reset(seed=3)
    bad = sum(env.step(np.array([-1, 0, 0, 0], dtype=np.float32))[1] for _ in range(500))
    assert total > bad
