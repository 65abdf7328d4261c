"""Every `qft export` writer refuses an output folder it cannot write: exit status 2, a message
naming the folder, and nothing the user had there touched."""

import pytest

import fmu_support as fs


@pytest.mark.parametrize("part", ["fmu", "ssp", "modelica", "report"])
def test_export_into_an_unwritable_folder_fails_naming_it(tmp_path, part):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    for out in (blocker, blocker / "sub"):
        p = fs.run_qft("export", part, "--out", out)
        assert p.returncode == 2, f"export {part} --out {out}: exit {p.returncode}\n{p.stderr}"
        assert str(out) in p.stderr and "error" in p.stderr, p.stderr
    assert blocker.read_text() == "not a folder"
