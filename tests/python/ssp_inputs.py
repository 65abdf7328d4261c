"""A design file and a plant file other than the paper's, for the SSP and Modelica export tests:
the paper's K scaled by 0.8 and a plant whose nominal ke is 60e3 N/m, made from the resources of
the FMU export (as test_fmu_loop.py's `custom` fixture does)."""

import json
import re
import zipfile

import fmu_support as fs

_cache = {}


def custom_inputs(tmp_path_factory):
    """{"design": path, "plant": path, "design_data": dict}, made once per session."""
    if "custom" not in _cache:
        fmus = fs.exported(tmp_path_factory)
        d = tmp_path_factory.mktemp("export-inputs")
        with zipfile.ZipFile(fmus["QftController"]) as z:
            design = json.loads(z.read("resources/design.json"))
        with zipfile.ZipFile(fmus["ActuatorLinear"]) as z:
            plant = z.read("resources/plant.toml").decode()
        design["controller"]["num"] = [0.8 * c for c in design["controller"]["num"]]
        (d / "design.json").write_text(json.dumps(design))
        plant, n = re.subn(r"(\[ke\]\s*\nnominal\s*=\s*)[^\n]+", r"\g<1>6e4", plant)
        assert n == 1, "the plant file has no [ke] table with a nominal value first"
        (d / "plant.toml").write_text(plant)
        _cache["custom"] = {"design": d / "design.json", "plant": d / "plant.toml", "design_data": design}
    return _cache["custom"]
