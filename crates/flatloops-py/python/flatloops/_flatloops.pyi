# Type stubs of the compiled module flatloops._flatloops (crates/flatloops-py/src).
import os
from typing import Any, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = Union[npt.NDArray[np.float64], Sequence[float], Sequence[Sequence[float]]]

CONTROLLER_NAMES: List[str]
VERSION: str

class ScenarioError(ValueError):
    """A bad scenario, spec or setting: the field, the value, what is allowed."""
    field: Optional[str]
    value: Optional[str]
    allowed: Optional[str]

def toml_from_json(json: str) -> str: ...
def run(toml: str, label: str) -> FlightResult: ...
def compare(toml: Optional[str], label: str, out: Optional[str] = None, series: bool = False) -> CompareResult: ...
def sweep(
    toml: str,
    label: str,
    out: str,
    base: Optional[str] = None,
    base_label: str = ...,
    threads: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
    series: bool = False,
) -> SweepResult: ...
def vehicle(name: str) -> Tuple[dict, dict]: ...
def vehicle_names() -> List[str]: ...

class FlightResult:
    name: str
    status: str
    time: npt.NDArray[np.float64]
    state: npt.NDArray[np.float64]
    setpoint: npt.NDArray[np.float64]
    virtual: npt.NDArray[np.float64]
    inputs: npt.NDArray[np.float64]
    V: npt.NDArray[np.float64]
    V_certificate: npt.NDArray[np.float64]
    summary: dict
    def write(self, out: Union[str, os.PathLike]) -> Tuple[str, str]: ...

class CompareResult:
    rows: List[dict]
    markdown: str
    csv: str
    stopped: List[str]

class SweepResult:
    total: int
    skipped: int
    ran: int
    elapsed: float
    results_path: str
    summary_path: str
    results: List[dict]

class Controller:
    """A controller of the registry on a preset vehicle."""
    name: str
    period: float
    vehicle: str
    settings: dict
    def __new__(
        cls,
        name: str,
        vehicle: str = "crazyflie",
        settings_json: Optional[str] = None,
        drag_model: str = "velocity",
        period: float = 0.001,
    ) -> "Controller": ...
    def reset(self) -> None: ...
    def control(
        self, t: float, state: ArrayLike, reference: ArrayLike, dt: Optional[float] = None
    ) -> Tuple[float, npt.NDArray[np.float64], str]:
        """One step: (thrust [N], torque [N m] (3,), status)."""
    def control_into(
        self, t: float, state: ArrayLike, reference: ArrayLike, out: npt.NDArray[np.float64], dt: Optional[float] = None
    ) -> int:
        """One step into out = [thrust, tau_x, tau_y, tau_z]; returns the status bits."""
    def control_many(
        self, t: float, states: ArrayLike, references: ArrayLike, dt: Optional[float] = None
    ) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.uint8]]:
        """N states at once on copies: (thrust (N,), torque (N, 3), status bits (N,))."""
    def time_rust_step(self, t: float, state: ArrayLike, reference: ArrayLike, n: int) -> float: ...
    def copy(self) -> "Controller": ...

class Trajectory:
    def __new__(cls, path_json: str, yaw_json: Optional[str] = None) -> "Trajectory": ...
    def at(self, t: float) -> npt.NDArray[np.float64]: ...
    def sample(self, times: ArrayLike) -> npt.NDArray[np.float64]: ...

class Plant:
    def __new__(cls, vehicle: str = "crazyflie", drag_model: str = "velocity", actuation: str = "rotors") -> "Plant": ...
    def initial_state(self, reference: ArrayLike) -> npt.NDArray[np.float64]: ...
    def step(self, state: ArrayLike, thrust: float, torque: ArrayLike, t: float, h: float) -> npt.NDArray[np.float64]: ...
    def rigid(self, state: ArrayLike) -> npt.NDArray[np.float64]: ...

class Task:
    time: float
    period: float
    duration: float
    ranges: Tuple[float, Tuple[float, float, float]]
    def __new__(cls, settings_json: str = "{}") -> "Task": ...
    def reset(self, seed: int, offset: Sequence[float]) -> npt.NDArray[np.float64]: ...
    def step(self, action: ArrayLike) -> Tuple[npt.NDArray[np.float64], float, bool, bool]: ...
    def state(self) -> npt.NDArray[np.float64]: ...
    def reference(self) -> npt.NDArray[np.float64]: ...
    def action_of(self, thrust: float, torque: ArrayLike) -> npt.NDArray[np.float64]: ...
    def observation_bound(self) -> npt.NDArray[np.float64]: ...
