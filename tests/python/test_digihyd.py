"""Tests of the digihyd Python module (python/): the same answers and messages as the command
line, numpy traces, and runs in parallel threads."""

import concurrent.futures
import csv
import json
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import digihyd

EXE = os.environ.get("DIGIHYD_EXE", "digihyd")
SOURCE = os.environ.get("DIGIHYD_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))


def config(name):
    return os.path.join(SOURCE, "configs", name)


def cli(*args):
    return subprocess.run([EXE, *args], capture_output=True, text=True)


def same_values(a, b, rel=1e-9, abs_tol=1e-12):
    """Equal structure and values, floats to a relative tolerance (and a tiny absolute one, so that
    a value near zero, such as the fitted sensor lag of a lag-free log, ~1e-10 s, may differ in its
    last bits as the others do)."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(
            same_values(a[k], b[k], rel, abs_tol) for k in a)
    if isinstance(a, list):
        return isinstance(b, list) and len(a) == len(b) and all(
            same_values(x, y, rel, abs_tol) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        return a == b or abs(a - b) <= rel * max(abs(a), abs(b)) + abs_tol
    return a == b


def without_timing(summary):
    return {k: v for k, v in summary.items() if k not in ("wall_time_s", "real_time_factor")}


def test_version_matches_the_program():
    assert cli("--version").stdout.strip() == digihyd.__version__


def test_shipped_configs_are_found():
    assert os.path.isfile(digihyd.config_path("w20-exhaust-3p3.yaml"))


def test_load_config():
    cfg = digihyd.load_config(config("w20-exhaust-3p3.yaml"))
    assert cfg.valve_kind == "banks"
    assert cfg.controller == "mbdc"
    assert cfg.rpm == 900
    assert cfg.cycles == 20
    assert "supply_bank" in cfg.yaml


def test_overrides_by_dotted_key():
    base = digihyd.load_config(config("w20-exhaust-3p3.yaml"))
    cfg = digihyd.load_config(config("w20-exhaust-3p3.yaml"),
                              overrides={"engine.rpm": 600, "supply.supply_pressure_mpa": "28 MPa",
                                         "simulation.cycles": 4})
    assert (cfg.rpm, cfg.cycles) == (600, 4)
    assert "28 MPa" in cfg.yaml
    assert (base.rpm, base.cycles) == (900, 20)  # a Config is never changed
    # The same overrides as "key=value" texts, on the loaded text: the same configuration.
    again = digihyd.parse_config(base.yaml, base.source,
                                 overrides=["engine.rpm=600", "supply.supply_pressure_mpa=28 MPa",
                                            "simulation.cycles=4"])
    assert again.yaml == cfg.yaml
    # simulate(path, overrides) runs what load_config(path, overrides) loads.
    at_600 = digihyd.load_config(config("w20-exhaust-3p3.yaml"), overrides={"engine.rpm": 600})
    run = digihyd.simulate(config("w20-exhaust-3p3.yaml"), cycles=1,
                           overrides={"engine.rpm": 600})
    assert without_timing(run.summary) == without_timing(digihyd.simulate(at_600, cycles=1).summary)
    assert run.summary != digihyd.simulate(base, cycles=1).summary


def test_bad_overrides_name_the_override():
    with pytest.raises(digihyd.InputError, match="override 'engine.rpmm=400'"):
        digihyd.load_config(config("w20-exhaust-3p3.yaml"), overrides={"engine.rpmm": 400})
    with pytest.raises(digihyd.InputError, match="engine.rpm"):
        digihyd.load_config(config("w20-exhaust-3p3.yaml"), overrides={"engine.rpm": -5})
    with pytest.raises(digihyd.InputError, match="="):
        digihyd.load_config(config("w20-exhaust-3p3.yaml"), overrides=["engine.rpm"])


def test_simulate_summary_and_trace_match_the_command_line(tmp_path):
    run = digihyd.simulate(config("w20-exhaust-3p3.yaml"), cycles=2, out=tmp_path / "py")
    assert run.summary["cycles"] == 2
    assert run.summary["controller"] == "mbdc"
    assert run.summary["banks"] == "3+3"
    result = cli("simulate", "--config", config("w20-exhaust-3p3.yaml"), "--cycles", "2",
                 "--json", "--out", str(tmp_path / "cli"))
    assert result.returncode == 0, result.stderr
    assert without_timing(run.summary) == without_timing(json.loads(result.stdout))

    # The trace: the columns of trace.csv, as numpy arrays, with its values (%.9g there).
    with open(tmp_path / "cli" / "trace.csv") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    header, values = rows[0], np.array(rows[1:], dtype=float)
    assert run.columns == header
    assert set(run.trace) == set(header)
    assert run.trace_array.shape == values.shape
    for j, name in enumerate(header):
        assert isinstance(run.trace[name], np.ndarray)
        np.testing.assert_allclose(run.trace[name], values[:, j], rtol=1e-8, atol=1e-300)
    assert np.all(np.diff(run.trace["time_s"]) > 0)
    assert (tmp_path / "py" / "summary.json").exists()


def test_simulate_defaults_to_the_shipped_default_case():
    run = digihyd.simulate(cycles=1)
    assert run.summary["controller"] == "mbdc" and run.summary["cycles"] == 1


def test_linearize_matches_the_command_line():
    result = cli("linearize", "--json", "--config", config("thesis-linear.yaml"))
    assert result.returncode == 0, result.stderr
    lin = digihyd.linearize(config("thesis-linear.yaml"))
    assert lin == json.loads(result.stdout)
    assert lin["natural_frequency_hz"] == pytest.approx(349.10, abs=0.01)


def test_fit_matches_the_command_line(tmp_path):
    log = tmp_path / "rig.csv"
    made = cli("rig-log", "--config", config("w20-exhaust-3p3.yaml"), "--out", str(log),
               "--duration", "0.3", "--perturb", "0.1", "--seed", "5")
    assert made.returncode == 0, made.stderr
    result = cli("fit", "--config", config("w20-exhaust-3p3.yaml"), "--log", str(log), "--json",
                 "--threads", "1")
    assert result.returncode == 0, result.stderr
    expected = json.loads(result.stdout)
    fitted = digihyd.fit(config("w20-exhaust-3p3.yaml"), [log], threads=1)
    timing = ("solve_time_s",)
    # The same fit, value for value: estimates and their sigmas agree to 1e-9 relative. (Not bit
    # for bit: the dense linear algebra rounds its last bits differently from run to run —
    # 5.3782149722412715e-06 against 5.378214972241275e-06 was seen, and B 1198557676.3344865
    # against ...882.)
    # The solver's message prints its last step norm in text (3.175300e-09 against 3.175299e-09
    # was seen): compared without it.
    for summary in (fitted, expected):
        summary["solver"].pop("message")
    assert same_values({k: v for k, v in fitted.items() if k not in timing},
                       {k: v for k, v in expected.items() if k not in timing})
    assert len(fitted["valves"]) == 6


def test_fit_choices_are_checked_as_on_the_command_line(tmp_path):
    log = str(tmp_path / "never-read.csv")
    cfg = config("w20-exhaust-3p3.yaml")
    # Named as arguments (the command line names its flags: --opening-shape).
    with pytest.raises(digihyd.InputError, match="fit: opening_shape must be select, linear"):
        digihyd.fit(cfg, [log], opening_shape="cubic")
    with pytest.raises(digihyd.InputError, match="fit: share takes bulk_modulus"):
        digihyd.fit(cfg, [log], share="delay_on")
    with pytest.raises(digihyd.InputError, match="fit: loss must be huber"):
        digihyd.fit(cfg, [log], loss="l1")


def test_flow_state_table_of_the_binary_banks():
    cfg = digihyd.load_config(config("w20-exhaust-3p3.yaml"))
    supply = digihyd.flow_state_table(cfg, "supply")
    # Binary 2.5/5/10 L/min at 0.5 MPa: eight states 2.5 L/min apart, code = state.
    np.testing.assert_allclose(supply["flow_lpm"], 2.5 * np.arange(8), atol=1e-9)
    np.testing.assert_array_equal(supply["code"], np.arange(8))
    np.testing.assert_array_equal(supply["open_valves"], [0, 1, 1, 2, 1, 2, 2, 3])
    assert supply["resolution"] == pytest.approx(1 / 7)
    assert supply["rating_dp_pa"] == pytest.approx(0.5e6)
    tank = digihyd.flow_state_table(cfg, edge="tank")
    np.testing.assert_allclose(tank["flow_lpm"], 4.5 * np.arange(8), atol=1e-9)
    with pytest.raises(digihyd.InputError, match="valves.kind: banks"):
        digihyd.flow_state_table(config("w20-exhaust-p.yaml"))


def test_errors_carry_the_command_line_message(tmp_path):
    missing = str(tmp_path / "nope.yaml")
    result = cli("simulate", "--config", missing, "--out", str(tmp_path / "o"))
    assert result.returncode == 2
    with pytest.raises(digihyd.InputError) as error:
        digihyd.load_config(missing)
    assert result.stderr == "digihyd: %s\n" % error.value
    assert isinstance(error.value, ValueError)

    bad = tmp_path / "bad.yaml"
    bad.write_text("engine:\n  rpm: 900\n  rpmm: 3\n")
    result = cli("simulate", "--config", str(bad), "--out", str(tmp_path / "o"))
    with pytest.raises(digihyd.InputError) as error:
        digihyd.simulate(bad, cycles=1)
    assert result.stderr == "digihyd: %s\n" % error.value
    assert "bad.yaml:3" in str(error.value)


def test_divergence_raises_simulation_diverged(tmp_path):
    # A 100 us RK4 step (the reference method) is far outside the stability region of the
    # contact and chamber modes.
    cfg = tmp_path / "diverge.yaml"
    cfg.write_text("controller:\n  period_ms: 1\nsimulation:\n  integrator: reference\n"
                   "  step_us: 100\n")
    result = cli("simulate", "--config", str(cfg), "--cycles", "1", "--out", str(tmp_path / "o"))
    assert result.returncode == 3
    with pytest.raises(digihyd.SimulationDiverged) as error:
        digihyd.simulate(cfg, cycles=1)
    assert result.stderr == "digihyd: %s\n" % error.value


def test_two_simulations_in_parallel_threads_give_the_serial_results():
    configs = [digihyd.load_config(config("w20-exhaust-3p3.yaml")),
               digihyd.load_config(config("w20-exhaust-p.yaml"))]
    serial = [digihyd.simulate(c, cycles=2) for c in configs]
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:
        parallel = list(pool.map(lambda c: digihyd.simulate(c, cycles=2), configs))
    for s, p in zip(serial, parallel):
        assert without_timing(s.summary) == without_timing(p.summary)
        assert s.columns == p.columns
        np.testing.assert_array_equal(s.trace_array, p.trace_array)


def test_a_run_releases_the_gil():
    # While a simulation runs in another thread, this thread keeps running Python code: had
    # the run held the GIL, this thread would stall for about the whole run.
    done = threading.Event()
    worker = threading.Thread(target=lambda: (digihyd.simulate(cycles=3), done.set()))
    start = last = time.perf_counter()
    worker.start()
    longest_stall = 0.0
    while not done.is_set():
        now = time.perf_counter()
        longest_stall = max(longest_stall, now - last)
        last = now
    worker.join()
    assert longest_stall < 0.5 * (time.perf_counter() - start)


def test_the_envelope_example_sweeps_speeds_like_single_runs():
    # examples/python/envelope.py without its plot: a thread-pool sweep equals one run per rpm.
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        "envelope", os.path.join(SOURCE, "examples", "python", "envelope.py"))
    envelope = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(envelope)
    cfg = digihyd.load_config(config("w20-exhaust-3p3.yaml"))
    rpms = [600.0, 900.0]
    mean, worst, seating = envelope.sweep(cfg, rpms, cycles=4, workers=2)
    assert mean.shape == worst.shape == seating.shape == (2,)
    for i, rpm in enumerate(rpms):
        settled = digihyd.simulate(cfg, cycles=4, overrides={"engine.rpm": rpm}).summary["settled"]
        assert worst[i] == pytest.approx(1e3 * settled["max_abs_tracking_error_m"]["worst"])
        assert mean[i] == pytest.approx(1e3 * settled["max_abs_tracking_error_m"]["mean"])
        assert mean[i] <= worst[i]
