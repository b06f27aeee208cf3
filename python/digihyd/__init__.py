"""digihyd from Python: simulate, linearize and fit the digital-hydraulic valve actuator.

    import digihyd
    run = digihyd.simulate(digihyd.config_path("w20-exhaust-3p3.yaml"), cycles=5,
                           overrides={"engine.rpm": 600})
    run.summary["last_cycle"]["max_abs_tracking_error_m"]   # summary.json as a dict
    run.trace["y_actuator_m"]                                # trace.csv columns as numpy arrays

Every run releases the GIL, so a thread pool runs several at once. Bad input raises
InputError (a ValueError), a diverged simulation SimulationDiverged (a RuntimeError), each with
the message the command line prints.
"""

import json
import os

import numpy as np

from . import _digihyd
from ._digihyd import Config, InputError, SimulationDiverged

__version__ = _digihyd.__version__
__all__ = ["Config", "InputError", "Run", "SimulationDiverged", "config_path", "data_dir",
           "fit", "flow_state_table", "linearize", "load_config", "parse_config", "simulate"]


def data_dir():
    """The folder holding the shipped configs/: $DIGIHYD_DATA_DIR, else the one this module
    was built or installed with."""
    env = os.environ.get("DIGIHYD_DATA_DIR")
    if env:
        return env
    from . import _paths
    return _paths.DATA_DIR


def config_path(name):
    """Path of a shipped configuration, e.g. config_path("w20-exhaust-3p3.yaml")."""
    return os.path.join(data_dir(), "configs", name)


def _yaml_value(value):
    """YAML text of an override value: numbers and booleans as YAML scalars, lists and dicts
    as JSON (which YAML reads), strings as written ("25 MPa", "[1, 2]")."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return repr(float(value)) if isinstance(value, (float, np.floating)) else str(int(value))
    if isinstance(value, str):
        return value
    if isinstance(value, np.ndarray):
        value = value.tolist()
    return json.dumps(value)


def _override_texts(overrides):
    if not overrides:
        return []
    if isinstance(overrides, dict):
        return ["%s=%s" % (key, _yaml_value(value)) for key, value in overrides.items()]
    return [str(o) for o in overrides]  # already "key=value"


def load_config(path, overrides=None):
    """Reads a YAML run configuration strictly, as the command line does. `overrides` maps
    dotted keys to values ({"engine.rpm": 600, "supply.supply_pressure_mpa": "28 MPa"}) or is a
    list of "key=value" texts. Returns a Config (immutable; shareable between threads)."""
    texts = _override_texts(overrides)
    if not texts:
        return _digihyd.load_config(os.fspath(path))
    return _digihyd.load_config_with_overrides(os.fspath(path), texts)


def parse_config(yaml_text, name="<string>", overrides=None):
    """A run configuration from YAML text (errors name `name`), with optional overrides."""
    cfg = _digihyd.parse_config(yaml_text, name)
    texts = _override_texts(overrides)
    return _digihyd.override_config(cfg, texts) if texts else cfg


def _config(config, overrides=None):
    if isinstance(config, Config):
        texts = _override_texts(overrides)
        return _digihyd.override_config(config, texts) if texts else config
    return load_config(config, overrides)


class Run:
    """A closed-loop run: `summary` (summary.json as a dict), `trace` (column name -> numpy
    array, the columns of trace.csv), `columns` (their order) and `trace_array` (rows x
    columns)."""

    def __init__(self, summary, columns, trace_array):
        self.summary = summary
        self.columns = list(columns)
        self.trace_array = trace_array
        self.trace = {name: trace_array[:, j] for j, name in enumerate(self.columns)}

    def __repr__(self):
        return "<digihyd.Run %s, %d cycles, %d trace rows>" % (
            self.summary.get("controller"), self.summary.get("cycles", 0), len(self.trace_array))


def simulate(config=None, cycles=None, overrides=None, out=None):
    """Closed-loop simulation (`digihyd simulate`). `config`: a path or a Config (default: the
    shipped w20-exhaust-3p3.yaml); `cycles`: default the configuration's; `out`: also write
    trace.csv, summary.json and plots into this folder. Returns a Run."""
    cfg = _config(config if config is not None else config_path("w20-exhaust-3p3.yaml"),
                  overrides)
    summary, columns, array = _digihyd.simulate(cfg, int(cycles or 0), os.fspath(out or ""))
    return Run(json.loads(summary), columns, array)


def linearize(config=None, out=None):
    """Linear analysis (`digihyd linearize --json`) of a YAML file with a `linear` section
    (default: the shipped thesis-linear.yaml). Returns the JSON object as a dict."""
    path = os.fspath(config if config is not None else config_path("thesis-linear.yaml"))
    return json.loads(_digihyd.linearize(path, os.fspath(out or "")))


def fit(config, logs, loss="huber", loss_scale=3.0, fit_dead_volume=False,
        fit_transition_pressure=False, equation_error_only=False, threads=0, out=None,
        overrides=None, ideal_sensor=False, opening_shape="select", share=()):
    """Valve-bank fit (`digihyd fit --json`) to one or more rig logs (paths). Returns the JSON
    object as a dict. The arguments are the command's flags: opening_shape select | linear |
    smooth | configured, ideal_sensor holds the p_A sensor lag at 0, share=["bulk_modulus"]
    fits one bulk modulus for every log."""
    if isinstance(logs, (str, os.PathLike)):
        logs = [logs]
    if isinstance(share, str):
        share = [share]
    result = _digihyd.fit(_config(config, overrides), [os.fspath(p) for p in logs], loss,
                          float(loss_scale), bool(fit_dead_volume),
                          bool(fit_transition_pressure), bool(ideal_sensor), opening_shape,
                          bool(equation_error_only), int(threads), list(share),
                          os.fspath(out or ""))
    return json.loads(result)


def flow_state_table(config, edge="supply", overrides=None):
    """The healthy flow-state table of a bank (edge "supply" for P->A or "tank" for A->T):
    dict of numpy arrays over the distinct states sorted by flow (k_sum [m^3/s/sqrt(Pa)],
    flow_lpm at the rating pressure drop, code, open_valves, merged_codes) and the scalars
    rating_dp_pa, valve_count, resolution."""
    return _digihyd.flow_state_table(_config(config, overrides), edge)
