# Type stubs of flatloops.controllers. The classes are made from the
# registry at import; tests/test_controllers.py checks that this file names
# every registry entry.
from typing import Any, Type

from ._flatloops import Controller as Controller

def class_name(name: str) -> str: ...
def by_name(name: str, vehicle: str = "crazyflie", **kwargs: Any) -> Controller: ...

class Flatness(Controller):
    NAME: str
    def __new__(cls, vehicle: str = "crazyflie", *, drag_model: str = "velocity", period: float = 0.001, **settings: Any) -> "Flatness": ...

class Pid(Controller):
    NAME: str
    def __new__(cls, vehicle: str = "crazyflie", *, drag_model: str = "velocity", period: float = 0.001, **settings: Any) -> "Pid": ...

class Se3(Controller):
    NAME: str
    def __new__(cls, vehicle: str = "crazyflie", *, drag_model: str = "velocity", period: float = 0.001, **settings: Any) -> "Se3": ...

class Backstepping(Controller):
    NAME: str
    def __new__(cls, vehicle: str = "crazyflie", *, drag_model: str = "velocity", period: float = 0.001, **settings: Any) -> "Backstepping": ...

class Smc(Controller):
    NAME: str
    def __new__(cls, vehicle: str = "crazyflie", *, drag_model: str = "velocity", period: float = 0.001, **settings: Any) -> "Smc": ...

class Nmpc(Controller):
    NAME: str
    def __new__(cls, vehicle: str = "crazyflie", *, drag_model: str = "velocity", period: float = 0.001, **settings: Any) -> "Nmpc": ...
