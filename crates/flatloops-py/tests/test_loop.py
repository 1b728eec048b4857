"""Vehicles, trajectories and the plant step in a loop written in Python:
the flatness controller holds a helix on the rotor plant."""

import numpy as np
import pytest

import flatloops
from flatloops.controllers import Flatness


def test_vehicles():
    assert flatloops.vehicle_names() == ["paper", "crazyflie"]
    v, a = flatloops.vehicle("crazyflie")
    assert v["mass"] == pytest.approx(0.027, rel=0.2) and a["arm_length"] > 0


def test_trajectory_derivatives_are_consistent():
    traj = flatloops.Trajectory(
        {"kind": "helix", "center": [0.0, 0.0], "semi_axes": [1.0, 1.0], "period": 10.0,
         "phase": 0.0, "climb_rate": 0.1, "start_height": 1.0},
        {"kind": "ramp", "offset": 0.0, "rate": 0.2},
    )
    r0, r1 = traj.at(1.0), traj.at(1.0 + 1e-6)
    assert r0.shape == (5, 4)
    assert np.allclose((r1[0] - r0[0]) / 1e-6, r0[1], atol=1e-5)
    assert traj.sample(np.array([0.0, 1.0])).shape == (2, 5, 4)
    assert np.array_equal(traj.sample([1.0])[0], r0)
    with pytest.raises(flatloops.ScenarioError):
        flatloops.Trajectory({"kind": "helix"})


def test_a_loop_of_ones_own_tracks_a_helix():
    plant = flatloops.Plant("crazyflie")
    traj = flatloops.Trajectory(
        {"kind": "helix", "center": [0.0, 0.0], "semi_axes": [0.5, 0.5], "period": 8.0,
         "phase": 0.0, "climb_rate": 0.0, "start_height": 1.0}
    )
    ctl = Flatness("crazyflie")
    x = plant.initial_state(traj.at(0.0))
    x[0] += 0.05
    h = 1e-3
    for k in range(3000):
        t = k * h
        thrust, torque, status = ctl.control(t, x, traj.at(t))
        x = plant.step(x, thrust, torque, t, h)
    err = np.linalg.norm(x[:3] - traj.at(3.0)[0, :3])
    assert err < 0.01, err
    assert plant.rigid(x).shape == (13,)
    assert np.linalg.norm(x[6:10]) == pytest.approx(1.0)
