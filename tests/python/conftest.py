"""Fixtures every FMU test file uses: the FMUs of one `qft export fmu` per session, and the fmpy
master of fmu_loop.py."""

import pytest

import fmu_support as fs


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return fs.exported(tmp_path_factory)


@pytest.fixture(scope="module")
def loop():
    return fs.require("fmu_loop")
