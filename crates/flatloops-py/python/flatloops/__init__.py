"""flatloops: flatness-based control in successive loops for quadrotors.

The Rust library behind the ``flatloops`` command line, from Python:

* :func:`run`, :func:`compare`, :func:`sweep` fly what the command line
  flies (a scenario or spec given as a path, a TOML string or a dict of the
  same shape) and return numpy arrays and dicts;
* :mod:`flatloops.controllers` holds one class per controller of the
  registry (``Flatness``, ``Pid``, ``Se3``, ``Backstepping``, ...), stepped on
  numpy states in a loop of your own;
* :class:`Plant`, :class:`Trajectory` and :func:`vehicle` are the other
  parts of such a loop;
* :mod:`flatloops.gym` is a Gymnasium environment (``flatloops/Quadrotor-v0``).

Every bad input raises :class:`ScenarioError` (a ``ValueError``) naming the
field, the value and what is allowed.

Conventions: SI units, z up, gravity along -z. A rigid-body state is
``[p (3), v (3), q = (w, x, y, z) (4), omega (3)]`` (the plant's has the four
rotor thrusts after it, 17 entries); a reference is a (5, 4) array, row k the
k-th time derivative, columns x, y, z and yaw.
"""

from __future__ import annotations

import json
import os
from typing import Any, Mapping, Optional, Tuple, Union

from . import _flatloops
from ._flatloops import (
    CONTROLLER_NAMES,
    Plant,
    ScenarioError,
    Trajectory as _Trajectory,
    VERSION as __version__,
)

__all__ = [
    "CONTROLLER_NAMES",
    "CompareResult",
    "FlightResult",
    "Plant",
    "ScenarioError",
    "SweepResult",
    "Trajectory",
    "compare",
    "run",
    "sweep",
    "vehicle",
    "vehicle_names",
]

Source = Union[str, "os.PathLike[str]", Mapping[str, Any]]


def _toml_of(source: Source) -> Tuple[str, str]:
    """The TOML text of a scenario or spec, and a label for messages.

    A mapping is written as TOML by the library (a dict of the file's
    shape); a path-like is read; a string is TOML text if it holds a newline
    or an ``=``, else a path.
    """
    if isinstance(source, Mapping):
        return _flatloops.toml_from_json(json.dumps(source)), "<dict>"
    if isinstance(source, os.PathLike) or (
        isinstance(source, str) and "\n" not in source and "=" not in source
    ):
        path = os.fspath(source)
        with open(path, encoding="utf-8") as f:
            return f.read(), str(path)
    if isinstance(source, str):
        return source, "<string>"
    raise TypeError(
        f"a scenario or spec is a path, a TOML string or a dict, not {type(source).__name__}"
    )


def _pandas():
    try:
        import pandas
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("to_pandas() needs pandas: pip install pandas") from e
    return pandas


class FlightResult:
    """One flight of a scenario (the paper's fully actuated form).

    Attributes: ``time`` (N,) [s]; ``state`` and ``setpoint`` (N, 12) in the
    paper's order [x, y, z, phi, theta, psi, and their rates]; ``virtual``
    (N, 6) the virtual setpoints x*7..x*12; ``inputs`` (N, 6)
    [v1, v2, v3, tau_phi, tau_theta, tau_psi]; ``V`` and ``V_certificate``
    (N,) the paper's Lyapunov function and the certificate; ``summary``
    the JSON summary ``flatloops run`` writes, as a dict; ``status``
    ("completed" or "stopped: ...").
    """

    def __init__(self, inner: "_flatloops.FlightResult") -> None:
        self._inner = inner
        self.name: str = inner.name
        self.status: str = inner.status
        self.time = inner.time
        self.state = inner.state
        self.setpoint = inner.setpoint
        self.virtual = inner.virtual
        self.inputs = inner.inputs
        self.V = inner.V
        self.V_certificate = inner.V_certificate
        self.summary: dict = inner.summary

    @property
    def rmse(self) -> list:
        """RMSE of x1..x12 against the reference (the summary's ``metrics.rmse``)."""
        return self.summary["metrics"]["rmse"]

    def write(self, out: Union[str, "os.PathLike[str]"]) -> Tuple[str, str]:
        """Writes flights/<name>.csv and .json into ``out`` as ``flatloops run`` does."""
        csv, js = self._inner.write(os.fspath(out))
        return str(csv), str(js)

    def to_pandas(self):
        """The time series as a pandas DataFrame (needs pandas)."""
        pd = _pandas()
        cols = {"t": self.time}
        for i in range(12):
            cols[f"x{i + 1}"] = self.state[:, i]
        for i in range(12):
            cols[f"x{i + 1}_ref"] = self.setpoint[:, i]
        for i in range(6):
            cols[f"x{i + 7}_virtual"] = self.virtual[:, i]
        for i in range(6):
            cols[f"u{i + 1}"] = self.inputs[:, i]
        cols["V"] = self.V
        cols["V_certificate"] = self.V_certificate
        return pd.DataFrame(cols)

    def __repr__(self) -> str:
        return f"FlightResult(name={self.name!r}, status={self.status!r}, samples={len(self.time)})"


class CompareResult:
    """A comparison: ``rows`` (one dict per flown cell), ``markdown`` and ``csv``
    (the tables ``flatloops compare`` writes) and ``stopped`` (messages of
    the cells that stopped or went non-finite)."""

    def __init__(self, inner: "_flatloops.CompareResult") -> None:
        self.rows: list = inner.rows
        self.markdown: str = inner.markdown
        self.csv: str = inner.csv
        self.stopped: list = inner.stopped

    def to_pandas(self):
        """The rows as a pandas DataFrame (needs pandas)."""
        return _pandas().DataFrame(self.rows)

    def __repr__(self) -> str:
        return f"CompareResult(rows={len(self.rows)})"


class SweepResult:
    """A sweep: ``results`` (every run in the results file, sorted by index,
    as dicts), ``total``, ``ran``, ``skipped``, ``elapsed`` [s],
    ``results_path`` and ``summary_path``."""

    def __init__(self, inner: "_flatloops.SweepResult") -> None:
        self.results: list = inner.results
        self.total: int = inner.total
        self.ran: int = inner.ran
        self.skipped: int = inner.skipped
        self.elapsed: float = inner.elapsed
        self.results_path: str = str(inner.results_path)
        self.summary_path: str = str(inner.summary_path)

    def to_pandas(self):
        """One row per run: index, seed, status, the parameters and the metrics (needs pandas)."""
        pd = _pandas()
        rows = []
        for r in self.results:
            row = {"index": r["index"], "seed": r["seed"], "status": r["status"]}
            row.update(r.get("params", {}))
            row.update(r.get("metrics", {}))
            rows.append(row)
        return pd.DataFrame(rows)

    def __repr__(self) -> str:
        return f"SweepResult(total={self.total}, ran={self.ran}, skipped={self.skipped})"


def run(scenario: Source) -> FlightResult:
    """Flies one scenario, as ``flatloops run`` does (without writing files).

    ``scenario`` is a path, a TOML string or a dict of the file's shape (see
    scenarios/paper/test1.toml). A flight that stops early returns normally
    with ``status`` saying why; a bad scenario raises ScenarioError.
    """
    text, label = _toml_of(scenario)
    return FlightResult(_flatloops.run(text, label))


def compare(
    spec: Optional[Source] = None,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    series: bool = False,
) -> CompareResult:
    """Flies a comparison (default: the shipped scenarios/compare.toml) on the
    Rust threads. With ``out``, writes compare.md and compare.csv there (and
    each flight's time series with ``series``)."""
    text, label = (None, "scenarios/compare.toml") if spec is None else _toml_of(spec)
    return CompareResult(
        _flatloops.compare(text, label, None if out is None else os.fspath(out), series)
    )


def sweep(
    spec: Source,
    out: Union[str, "os.PathLike[str]"],
    compare: Optional[Source] = None,
    threads: Optional[int] = None,
    shard: Optional[Tuple[int, int]] = None,
    series: bool = False,
) -> SweepResult:
    """Flies a sweep into the folder ``out`` (results.jsonl and summary.md),
    as ``flatloops sweep`` does: on ``threads`` Rust threads (default one per
    core), resuming what ``out`` already holds; ``compare`` is the base
    comparison (default the shipped one), ``shard`` a slice ``(k, n)``."""
    text, label = _toml_of(spec)
    if compare is None:
        base, base_label = None, "--compare not given: the built-in one"
    else:
        base, base_label = _toml_of(compare)
    return SweepResult(
        _flatloops.sweep(
            text, label, os.fspath(out), base, base_label, threads, shard, series
        )
    )


def vehicle(name: str = "crazyflie") -> Tuple[dict, dict]:
    """The parameters of a preset vehicle and of its airframe, as dicts."""
    return _flatloops.vehicle(name)


def vehicle_names() -> list:
    """The preset vehicles' names."""
    return _flatloops.vehicle_names()


class Trajectory(_Trajectory):
    """A flat-output reference: ``Trajectory(path, yaw=None)`` with ``path`` a
    dict as a scenario's ``[trajectory]`` table (``kind`` "helix", "hover" or
    "step"), ``yaw`` a signal dict (``kind`` "constant", "ramp" or "sine").
    ``.at(t)`` gives the (5, 4) reference, ``.sample(times)`` (N, 5, 4)."""

    def __new__(cls, path: Mapping[str, Any], yaw: Optional[Mapping[str, Any]] = None):
        return super().__new__(cls, json.dumps(path), None if yaw is None else json.dumps(yaw))


from . import controllers  # noqa: E402  (needs the names above)
