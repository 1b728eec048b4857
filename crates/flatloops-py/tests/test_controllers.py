"""The registry's controllers from Python give the Rust library's commands
bit for bit: random states and references go through the package and
through the `controller_commands` example (the library called from Rust),
in the same order on one controller, so that memory (integrators) is
carried the same way; every number is compared by its bits."""

import json
import pathlib
import subprocess

import numpy as np
import pytest

import flatloops
import flatloops.controllers as fc


def random_calls(rng, n, vehicle_scale):
    calls = []
    for i in range(n):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        if i % 3 == 0:  # near level, as in flight
            q = np.array([1.0, *rng.normal(scale=0.1, size=3)])
        state = np.concatenate(
            [rng.uniform(-1, 1, 3) * vehicle_scale, rng.uniform(-1, 1, 3), q, rng.uniform(-2, 2, 3)]
        )
        reference = rng.uniform(-1, 1, (5, 4)) * np.array([vehicle_scale] * 3 + [1.0])
        calls.append({"t": i * 1e-3, "dt": 1e-3, "state": state.tolist(), "reference": reference.tolist()})
    return calls


def rust_commands(program, name, vehicle, calls, settings=None):
    doc = {"controller": name, "vehicle": vehicle, "drag_model": "velocity", "settings": settings, "calls": calls}
    p = subprocess.run([str(program)], input=json.dumps(doc), capture_output=True, text=True, check=True)
    return json.loads(p.stdout)["commands"]


def bits(x):
    return float(x).hex()


def test_every_registry_entry_has_a_class_and_a_stub():
    stub = (pathlib.Path(fc.__file__).with_suffix(".pyi")).read_text()
    assert len(flatloops.CONTROLLER_NAMES) >= 4
    for name in flatloops.CONTROLLER_NAMES:
        cls = getattr(fc, fc.class_name(name))
        assert issubclass(cls, fc.Registered) and issubclass(cls, fc.Controller)
        assert cls.NAME == name and cls().name == name
        assert f"class {fc.class_name(name)}(Registered)" in stub
    with pytest.raises(TypeError, match="names no controller"):
        fc.Registered()


@pytest.mark.parametrize("name", flatloops.CONTROLLER_NAMES)
@pytest.mark.parametrize("vehicle, scale", [("crazyflie", 1.0), ("paper", 5.0)])
def test_commands_equal_rusts_bit_for_bit(commands_program, name, vehicle, scale):
    rng = np.random.default_rng(abs(hash((name, vehicle))) % 2**32)
    calls = random_calls(rng, 300, scale)
    expected = rust_commands(commands_program, name, vehicle, calls)
    c = fc.by_name(name, vehicle)
    out = np.zeros(4)
    codes = set()
    for call, want in zip(calls, expected):
        thrust, torque, status = c.control(call["t"], np.array(call["state"]), np.array(call["reference"]), dt=call["dt"])
        assert bits(thrust) == bits(want["thrust"])
        assert [bits(v) for v in torque] == [bits(v) for v in want["torque"]]
        codes.add(want["status"])
    # The same again through the allocation-free call, after a reset.
    c.reset()
    for call, want in zip(calls, expected):
        code = c.control_into(call["t"], call["state"], call["reference"], out, dt=call["dt"])
        assert [bits(v) for v in out] == [bits(want["thrust"])] + [bits(v) for v in want["torque"]]
        assert code == want["status"]
    assert len(codes) >= 1


def test_settings_are_applied_as_in_rust(commands_program):
    rng = np.random.default_rng(7)
    calls = random_calls(rng, 50, 1.0)
    settings = {"k_position": [3.0, 3.0, 2.0], "limits": {"tilt_max": 0.5}}
    expected = rust_commands(commands_program, "flatness", "crazyflie", calls, settings)
    c = fc.Flatness(**settings)
    assert c.settings["k_position"] == [3.0, 3.0, 2.0] and c.settings["limits"]["tilt_max"] == 0.5
    for call, want in zip(calls, expected):
        thrust, torque, _ = c.control(call["t"], call["state"], call["reference"], dt=call["dt"])
        assert bits(thrust) == bits(want["thrust"])


def test_control_many_is_the_single_call_on_copies():
    rng = np.random.default_rng(3)
    calls = random_calls(rng, 64, 1.0)
    states = np.array([c["state"] for c in calls])
    refs = np.array([c["reference"] for c in calls])
    for name in flatloops.CONTROLLER_NAMES:
        c = fc.by_name(name)
        thrust, torque, status = c.control_many(0.0, states, refs)
        assert thrust.shape == (64,) and torque.shape == (64, 3) and status.dtype == np.uint8
        for i in range(64):
            one = c.copy()
            out = np.zeros(4)
            code = one.control_into(0.0, states[i], refs[i], out)
            assert [bits(v) for v in out] == [bits(thrust[i])] + [bits(v) for v in torque[i]]
            assert code == status[i]
        # One reference for every state.
        t1, _, _ = c.control_many(0.0, states, refs[0])
        assert bits(t1[5]) == bits(c.copy().control(0.0, states[5], refs[0])[0])


def test_reset_clears_memory():
    c = fc.Pid()
    ref = np.zeros((5, 4))
    ref[0, 2] = 0.01  # 1 cm below the reference: inside every limit
    x = np.zeros(13)
    x[6] = 1.0
    first = c.control(0.0, x, ref)[0]
    for i in range(100):
        c.control(i * 1e-3, x, ref)
    assert c.control(0.1, x, ref)[0] != first  # the integrator has wound up
    c.reset()
    assert c.control(0.0, x, ref)[0] == first
