"""One class per controller of the registry, made from the registry itself
(``flatloops.CONTROLLER_NAMES``): ``Flatness``, ``Pid``, ``Se3``,
``Backstepping`` and any controller added to it later.

Each is ``Name(vehicle="crazyflie", *, drag_model="velocity", period=0.001,
**settings)``: the controller on a preset vehicle ("paper" or "crazyflie"),
``settings`` the fields of its ``[controllers.<name>]`` table merged over its
defaults for the vehicle (e.g. ``Flatness(k_position=[3.0, 3.0, 2.0])``).

``c.control(t, state, reference, dt=None) -> (thrust, torque, status)``
steps it once (state (13,) or (17,), reference (5, 4)); ``c.reset()`` clears
its memory; ``c.control_many(t, states, references)`` evaluates N states at
once without changing it.
"""

from __future__ import annotations

import json
from typing import Any, Dict, Type

from ._flatloops import CONTROLLER_NAMES, Controller

__all__ = ["Controller", "Registered", "by_name", "class_name"]


def class_name(name: str) -> str:
    """The class name of registry name ``name`` (``se3`` -> ``Se3``)."""
    return "".join(part[:1].upper() + part[1:] for part in name.split("_"))


class Registered(Controller):
    """The base of the registry's classes: ``cls(vehicle, *, drag_model,
    period, **settings)`` builds the controller named ``cls.NAME``."""

    NAME: str = ""

    def __new__(cls, vehicle: str = "crazyflie", *, drag_model: str = "velocity",
                period: float = 0.001, **settings: Any):
        if not cls.NAME:
            raise TypeError("Registered names no controller: use one of its classes or by_name")
        return Controller.__new__(
            cls, cls.NAME, vehicle, json.dumps(settings) if settings else None, drag_model, period
        )


def _make(name: str) -> Type[Registered]:
    doc = (
        f"The registry's ``{name}`` controller: "
        f"``{class_name(name)}(vehicle='crazyflie', *, drag_model='velocity', period=0.001, **settings)``; "
        f"settings are the fields of a ``[controllers.{name}]`` table."
    )
    return type(class_name(name), (Registered,), {"__doc__": doc, "NAME": name, "__module__": __name__})


_CLASSES: Dict[str, Type[Registered]] = {n: _make(n) for n in CONTROLLER_NAMES}
globals().update({class_name(n): c for n, c in _CLASSES.items()})
__all__ += [class_name(n) for n in CONTROLLER_NAMES]


def by_name(name: str, vehicle: str = "crazyflie", **kwargs: Any) -> Controller:
    """The controller of registry name ``name`` (as in a scenario file)."""
    if name not in _CLASSES:
        return Controller(name, vehicle)  # raises ScenarioError naming what is allowed
    return _CLASSES[name](vehicle, **kwargs)
