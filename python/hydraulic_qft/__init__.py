"""Robust QFT force control of a hydraulic actuator, from Python: the same Rust core as the `qft`
program, so every result here equals the program's.

    import hydraulic_qft as h
    h.analyze()["worst_m"]          # 1.4523: the paper's design over 3^10 plants
    d = h.design()                   # K and F for the paper's actuator, verified
    t, force = h.step()              # nominal closed-loop force for a 1000 N step

`plant` is a plant TOML file (None: the paper's actuator, Table 1); `design` is "paper" or a design
JSON file. Bad input raises ValueError naming the field.
"""

import json
import os
import tempfile

import numpy as np

from . import _core

__all__ = ["analyze", "design", "step", "DesignError"]


class DesignError(ValueError):
    """No design meets the specs: the message says why (a spec no controller meets, naming the
    frequency, or the closest candidate of the structures tried)."""


def _path(p):
    return None if p is None else os.fspath(p)


def analyze(plant=None, design="paper", vary=None, points=3, dense=2000):
    """The robust analysis of `design` over the plant grid: the dict of `qft analyze --json`
    (tracking spread and bounds at the design frequencies, worst |L/(1+L)| over `dense`
    frequencies from 0.01 to 1000 rad/s, unstable closed loops, crossover, bandwidth, each
    weighted spec). `vary` lists the parameters varied (default all ten), `points` per parameter."""
    if vary is not None and not isinstance(vary, str):
        vary = ",".join(vary)
    return json.loads(_core.analyze(_path(plant), os.fspath(design), vary, int(points), int(dense)))


def design(plant=None, specs="paper", m=None, ms=None, structure="auto", seed=0):
    """Designs K and F (`qft design`): the design JSON's content (`controller`, `prefilter`,
    `specs`) with the engine's `outcome` (structure, order, gain, cost, analysis). `specs` is
    "paper" or a design JSON file whose specs are used; `m` and `ms` replace M and add a
    sensitivity peak. Raises DesignError when no design meets the specs."""
    try:
        text, outcome = _core.design(_path(plant), os.fspath(specs), m, ms, structure, int(seed))
    except ValueError as e:
        if "no design" in str(e) or "no controller" in str(e) or "no loop value" in str(e):
            raise DesignError(str(e)) from None
        raise
    return {**json.loads(text), "outcome": json.loads(outcome)}


def step(design="paper", plant=None, amplitude=1000.0, t_end=3.0, dt=1e-3):
    """The nominal closed-loop force F T of `design` for a reference step of `amplitude` N, as
    `qft step --json`: (time s, force N) numpy arrays. `design` may also be a dict from
    `design()`."""
    if isinstance(design, dict):
        with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
            json.dump({k: design[k] for k in ("controller", "prefilter", "specs")}, f)
        try:
            return step(f.name, plant, amplitude, t_end, dt)
        finally:
            os.unlink(f.name)
    t, force = _core.step(os.fspath(design), _path(plant), float(amplitude), float(t_end), float(dt))
    return np.asarray(t), np.asarray(force)
