"""Extreme numbers for every numeric field of a design file: shared by the command fuzz
(`test_command_fuzz.py`) and the server's route fuzz (`test_serve.py`), issue 23."""

import json

import hydraulic_qft as h

# Zeros of both signs, subnormals, the edges of the reader's ranges (1e-100..1e100 for
# coefficients, 1e-4..1e6 rad/s for frequencies) and past them, the largest double.
EXTREMES = [0.0, -0.0, -1.0, 1e-320, 5e-324, 1e-101, 1e-100, 1e100, 1e101, 1e300, -1e300, 1.7976931348623157e308,
            1e-300, 2e6, 1e-5, 3.0]


def weighted_design():
    """The paper's design with one weighted spec of each kind: every numeric field the file has."""
    d = h.Design.paper().data
    d["specs"]["sensitivity"] = {"weight": {"num": [2.0], "den": [1.0]}, "from": 0.01, "to": 1000.0}
    d["specs"]["input_disturbance"] = {"weight": {"num": [1e-3, 0.0], "den": [1.0, 1.0]}, "from": 0.01, "to": 10.0}
    d["specs"]["control_effort"] = {"weight": {"num": [0.05], "den": [1.0]}, "from": 0.01, "to": 1000.0}
    return d


def numeric_paths(v, path=()):
    """The path (keys and indices) of every number in the JSON value `v`."""
    if isinstance(v, dict):
        return [p for k, x in v.items() for p in numeric_paths(x, path + (k,))]
    if isinstance(v, list):
        return [p for i, x in enumerate(v) for p in numeric_paths(x, path + (i,))]
    return [path] if isinstance(v, (int, float)) and not isinstance(v, bool) else []


def with_value(v, path, value):
    """A copy of `v` with the number at `path` replaced by `value`."""
    v = json.loads(json.dumps(v))
    target = v
    for k in path[:-1]:
        target = target[k]
    target[path[-1]] = value
    return v
