"""run, compare and sweep from Python give the command line's results, bit
for bit: the same scenario through `flatloops run` / `compare` / `sweep` and
through the package, the numbers read back from the files the command line
writes."""

import json
import pathlib
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import flatloops

FIXTURES = pathlib.Path(__file__).resolve().parents[2] / "flatloops-cli" / "tests" / "fixtures"

SHORT_COMPARE = (FIXTURES / "compare_crazyflie.toml").read_text()

SWEEP_1000 = """
seed = 5
group_by = ["controller"]
[fixed]
flight = "circle"
[random]
runs = 1000
""" + (FIXTURES / "random_controller_mass.toml").read_text()


def cli_run(cli, *args):
    return subprocess.run([str(cli), *args], capture_output=True, text=True)


def test_run_gives_the_cli_rmse_to_the_last_bit(cli, root, tmp_path):
    scenario = root / "scenarios" / "paper" / "test1.toml"
    p = cli_run(cli, "run", str(scenario), "--out", str(tmp_path), "--no-report")
    assert p.returncode == 0, p.stderr
    with open(tmp_path / "flights" / "test1.json") as f:
        written = json.load(f)
    r = flatloops.run(scenario)
    assert r.status == "completed"
    assert r.rmse == written["metrics"]["rmse"]
    assert [float(x).hex() for x in r.rmse] == [float(x).hex() for x in written["metrics"]["rmse"]]
    assert r.summary["metrics"] == written["metrics"]
    assert r.state.shape == (4001, 12) and r.setpoint.shape == (4001, 12)
    assert r.inputs.shape == (4001, 6) and r.virtual.shape == (4001, 6)
    assert r.time[0] == 0.0 and r.time[-1] == pytest.approx(40.0)
    assert r.V.shape == (4001,) and r.V_certificate.shape == (4001,)
    # The arrays are the flight the RMSE was taken over.
    e = r.state[:, 0] - r.setpoint[:, 0]
    assert np.sqrt(np.mean(e**2)) == pytest.approx(r.rmse[0], rel=1e-12)


def test_a_dict_and_a_toml_string_fly_the_same_bits_as_the_file(root):
    tomllib = pytest.importorskip("tomllib")
    path = root / "scenarios" / "paper" / "test3.toml"
    text = path.read_text()
    from_file = flatloops.run(path)
    from_text = flatloops.run(text)
    from_dict = flatloops.run(tomllib.loads(text))
    assert from_file.summary["metrics"] == from_text.summary["metrics"] == from_dict.summary["metrics"]
    assert np.array_equal(from_file.state, from_dict.state)


def test_write_gives_the_files_of_the_cli(cli, root, tmp_path):
    scenario = root / "scenarios" / "paper" / "test2.toml"
    assert cli_run(cli, "run", str(scenario), "--out", str(tmp_path / "cli"), "--no-report").returncode == 0
    csv, js = flatloops.run(scenario).write(tmp_path / "py")
    assert open(csv).read() == (tmp_path / "cli" / "flights" / "test2.csv").read_text()
    assert json.load(open(js)) == json.loads((tmp_path / "cli" / "flights" / "test2.json").read_text())


def test_compare_gives_the_cli_table(cli, tmp_path):
    spec = tmp_path / "compare.toml"
    spec.write_text(SHORT_COMPARE)
    p = cli_run(cli, "compare", str(spec), "--out", str(tmp_path / "cli"), "--no-report")
    assert p.returncode == 0, p.stderr
    r = flatloops.compare(spec)
    assert r.csv == (tmp_path / "cli" / "compare.csv").read_text()
    assert r.markdown == (tmp_path / "cli" / "compare.md").read_text()
    assert len(r.rows) == 8 and all(row["ok"] for row in r.rows)
    r.rows[0]["position_rmse"] > 0.0
    flatloops.compare(SHORT_COMPARE, out=tmp_path / "py")
    assert (tmp_path / "py" / "compare.csv").read_text() == r.csv


def results_by_index(path):
    lines = [l for l in path.read_text().splitlines() if l.strip()]
    return sorted(lines, key=lambda l: json.loads(l)["index"])


def test_a_1000_flight_sweep_gives_the_cli_bits(cli, tmp_path):
    spec, base = tmp_path / "sweep.toml", tmp_path / "base.toml"
    spec.write_text(SWEEP_1000)
    base.write_text(SHORT_COMPARE.replace("duration = 1.0", "duration = 0.5"))
    p = cli_run(cli, "sweep", str(spec), "--out", str(tmp_path / "cli"), "--compare", str(base))
    assert p.returncode == 0, p.stderr
    r = flatloops.sweep(spec, out=tmp_path / "py", compare=base, threads=2)
    assert (r.total, r.ran, r.skipped) == (1000, 1000, 0)
    cli_lines = results_by_index(tmp_path / "cli" / "results.jsonl")
    py_lines = results_by_index(tmp_path / "py" / "results.jsonl")
    assert len(cli_lines) == 1000
    assert py_lines == cli_lines  # the same text: the same bits
    assert [json.loads(l) for l in cli_lines] == r.results
    assert all(x["status"] == "ok" for x in r.results)
    # Run again: everything is there, nothing is flown.
    again = flatloops.sweep(spec, out=tmp_path / "py", compare=base)
    assert (again.ran, again.skipped) == (0, 1000)


def test_flights_release_the_gil(root):
    scenario = root / "scenarios" / "paper" / "test1.toml"
    count = [0]
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            count[0] += 1

    t = threading.Thread(target=spin)
    t.start()
    time.sleep(0.01)
    before = count[0]
    flatloops.run(scenario)  # about 0.1 s of Rust
    during = count[0] - before
    stop.set()
    t.join()
    # Holding the GIL, the other thread would not count at all during the flight.
    assert during > 1000, during


def test_to_pandas_when_pandas_is_there(root):
    pd = pytest.importorskip("pandas")
    r = flatloops.run(root / "scenarios" / "paper" / "test1.toml")
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == 4001
    assert list(df.columns[:3]) == ["t", "x1", "x2"]
    assert flatloops.compare(SHORT_COMPARE).to_pandas().shape[0] == 8
