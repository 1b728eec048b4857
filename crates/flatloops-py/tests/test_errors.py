"""Bad input raises ScenarioError naming the field (and, for a value out of
range, the value and what is allowed); nothing crashes."""

import copy

import numpy as np
import pytest

import flatloops
from flatloops.controllers import Flatness

SCENARIO = {
    "name": "t",
    "description": "a short hover",
    "vehicle": {"preset": "paper", "drag_model": "position"},
    "trajectory": {"kind": "hover", "position": [0.0, 0.0, 1.0]},
    "gains": {"k1": [2.0] * 6, "k2": [2.0] * 6},
    "simulation": {
        "duration": 1.0,
        "step": 0.001,
        "control": "held",
        "control_rate": 1000.0,
        "sample_interval": 0.01,
    },
}


def with_(path, value):
    d = copy.deepcopy(SCENARIO)
    node = d
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return d


def test_the_good_dict_flies():
    assert flatloops.run(SCENARIO).status == "completed"


@pytest.mark.parametrize(
    "path, value, field",
    [
        (("simulation", "step"), -0.001, "simulation.step"),
        (("simulation", "duration"), 0.0, "simulation.duration"),
        (("gains", "k1"), [2.0, 2.0, 2.0, 2.0, 2.0, -1.0], "gains.k1"),
    ],
)
def test_a_value_out_of_range_names_field_value_and_allowed(path, value, field):
    with pytest.raises(flatloops.ScenarioError) as e:
        flatloops.run(with_(path, value))
    assert e.value.field is not None and e.value.field.startswith(field)
    assert e.value.value is not None and e.value.allowed
    assert field in str(e.value)


def test_an_unknown_field_is_named():
    with pytest.raises(flatloops.ScenarioError) as e:
        flatloops.run(with_(("simulation", "stepp"), 0.001))
    assert e.value.field == "stepp"


def test_a_missing_field_is_named():
    d = copy.deepcopy(SCENARIO)
    del d["gains"]
    with pytest.raises(flatloops.ScenarioError) as e:
        flatloops.run(d)
    assert e.value.field == "gains"


def test_a_wrong_type_is_named():
    with pytest.raises(flatloops.ScenarioError) as e:
        flatloops.run(with_(("simulation", "duration"), "long"))
    assert e.value.field == "duration"


def test_none_is_refused():
    with pytest.raises(flatloops.ScenarioError):
        flatloops.run(with_(("description",), None))


def test_scenario_error_is_a_value_error():
    assert issubclass(flatloops.ScenarioError, ValueError)


def test_a_bad_compare_spec_names_the_field():
    spec = {
        "vehicle": "crazyflie",
        "drag_model": "velocity",
        "duration": -1.0,
        "flights": [{"name": "h", "path": {"kind": "hover", "position": [0.0, 0.0, 1.0]}}],
        "disturbances": [{"name": "nominal"}],
    }
    with pytest.raises(flatloops.ScenarioError) as e:
        flatloops.compare(spec)
    assert e.value.field == "duration"
    spec["duration"] = 1.0
    spec["controllers"] = {"flatness": {"k_position": [1.0, -1.0, 1.0]}}
    with pytest.raises(flatloops.ScenarioError) as e:
        flatloops.compare(spec)
    assert e.value.field.startswith("controllers.flatness.k_position")


def test_a_bad_sweep_spec_names_the_parameter(tmp_path):
    with pytest.raises(flatloops.ScenarioError) as e:
        flatloops.sweep({"seed": 1, "grid": {"parameters": {"not_a_parameter": [1.0]}}}, out=tmp_path / "s")
    assert e.value.field == "not_a_parameter"
    assert not (tmp_path / "s").exists()


def test_bad_controller_settings_name_the_field():
    with pytest.raises(flatloops.ScenarioError) as e:
        Flatness(k_position=[1.0, -1.0, 1.0])
    assert e.value.field.startswith("controllers.flatness.k_position")
    with pytest.raises(flatloops.ScenarioError) as e:
        Flatness(k_pos=[1.0, 1.0, 1.0])
    assert e.value.field == "controllers.flatness.k_pos"
    with pytest.raises(flatloops.ScenarioError) as e:
        Flatness(k_position=[1.0, 1.0])  # the library names the table only
    assert e.value.field.startswith("controllers.flatness")
    with pytest.raises(flatloops.ScenarioError) as e:
        Flatness(vehicle="jumbo")
    assert e.value.field == "vehicle"


def test_a_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(OSError):
        flatloops.run(tmp_path / "nothing.toml")


def test_bad_shapes_raise_and_bad_numbers_fall_back():
    c = Flatness()
    ref = np.zeros((5, 4))
    with pytest.raises(ValueError):
        c.control(0.0, np.zeros(12), ref)
    with pytest.raises(ValueError):
        c.control(0.0, np.zeros(13), np.zeros((4, 4)))
    x = np.zeros(13)
    x[6] = 1.0
    x[0] = np.nan
    thrust, torque, status = c.control(0.0, x, ref)
    assert status.startswith("fallback") and np.isfinite(thrust) and np.all(np.isfinite(torque))
    # A zero quaternion is no attitude: a fallback, not a crash.
    thrust, torque, status = c.control(0.0, np.zeros(13), ref)
    assert status.startswith("fallback") and np.isfinite(thrust)
