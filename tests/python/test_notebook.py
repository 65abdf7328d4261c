"""examples/hydraulic_qft.ipynb runs: each code cell executed in order in one namespace (plain
execution, as a kernel would), so the example users read cannot rot. Its last cell checks the
exported closed loop in fmpy against the exact step of `hydraulic_qft.step`."""

import json

import fmu_support as fs

NOTEBOOK = fs.REPO / "examples" / "hydraulic_qft.ipynb"


def test_every_cell_of_the_example_notebook_runs():
    cells = json.loads(NOTEBOOK.read_text())["cells"]
    code = [c for c in cells if c["cell_type"] == "code"]
    assert code, "the notebook has no code cell"
    namespace = {}
    for i, cell in enumerate(code):
        exec(compile("".join(cell["source"]), f"{NOTEBOOK.name} cell {i}", "exec"), namespace)
