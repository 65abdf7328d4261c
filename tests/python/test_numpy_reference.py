"""Checks of the numpy reference (numpy_analysis.py) against the paper and python-control.

These need no Rust build. The Rust-dependent comparisons are in test_analyze.py.
"""

import math

import control as ct
import numpy as np
import pytest

import numpy_analysis as na


@pytest.fixture(scope="module")
def full():
    return na.analyze()


@pytest.fixture(scope="module")
def table3():
    return na.analyze(vary=na.PAPER_TABLE3_VARY)


def test_table2_bounds_to_1e_4_db(full):
    # The paper prints four decimals: every value must agree to 1e-4 dB.
    np.testing.assert_allclose(full["bu_db"], na.PAPER_TABLE2_BU_DB, rtol=0, atol=1e-4)
    np.testing.assert_allclose(full["bl_db"], na.PAPER_TABLE2_BL_DB, rtol=0, atol=1e-4)


def test_table3_to_0_01_db(table3):
    assert table3["plants"] == 243
    np.testing.assert_allclose(table3["cl_max_db"], na.PAPER_TABLE3_MAX_DB, rtol=0, atol=0.01)
    np.testing.assert_allclose(table3["cl_min_db"], na.PAPER_TABLE3_MIN_DB, rtol=0, atol=0.01)


def test_template_at_5_rad_s_on_full_grid(full):
    t = full["template"]
    assert full["plants"] == 59049
    # The paper gives two decimals.
    for key, want in na.PAPER_TEMPLATE_5.items():
        assert t[key] == pytest.approx(want, abs=0.005), key


def test_nominal_crossover_and_bandwidth(full):
    assert full["crossover_rad_s"] == pytest.approx(17.1, abs=0.1)
    assert full["bandwidth_rad_s"] == pytest.approx(27.0, abs=0.1)


def _nominal_control():
    d = na.paper_design()
    p = {k: v[0] for k, v in na.PAPER_PLANT.items()}
    s = ct.tf("s")
    G = (
        p["ksp"] / (p["tau"] * s + 1) * p["Ks"] * p["ke"] * (p["Ai"] + p["Ao"])
        / ((p["Kp"] + p["C"] * s) * (p["ma"] * s**2 + p["d"] * s + p["ke"]) + (p["Ai"] ** 2 + p["Ao"] ** 2) * s)
    )
    K = ct.tf(d["controller"]["num"], d["controller"]["den"])
    return G, K


def test_nominal_against_python_control(full):
    """A third tool for the nominal loop: python-control's margin, bandwidth, poles, freqresp."""
    G, K = _nominal_control()
    L = G * K
    T = ct.feedback(L, 1)
    _, _, _, wc = ct.margin(L)
    assert full["crossover_rad_s"] == pytest.approx(wc, rel=1e-8)
    assert full["bandwidth_rad_s"] == pytest.approx(ct.bandwidth(T, dbdrop=-3), rel=1e-8)
    poles = np.sort_complex(T.poles())
    ours = np.sort_complex(na.closed_loop_poles(na.nominal_params(), na.paper_design()["controller"])[0])
    np.testing.assert_allclose(ours, poles, rtol=1e-9)
    w = np.array(na.DESIGN_FREQUENCIES)
    np.testing.assert_allclose(na.plant_resp(na.nominal_params(), w)[0], G(1j * w), rtol=1e-12)


def test_batched_companion_roots_match_numpy_roots():
    par = na.plant_grid()[::997]
    K = na.paper_design()["controller"]
    poles = na.closed_loop_poles(par, K)
    num_g, den_g = na.plant_polys(par)
    for i in range(par.shape[0]):
        char = np.polyadd(np.polymul(den_g[i], K["den"]), np.polymul(num_g[i], K["num"]))
        np.testing.assert_allclose(np.sort_complex(poles[i]), np.sort_complex(np.roots(char)), rtol=1e-8)


def test_plant_poly_matches_plant_response():
    par = na.plant_grid()[::1231]
    w = np.logspace(-2, 3, 50)
    num, den = na.plant_polys(par)
    s = 1j * w
    from_polys = np.array([np.polyval(num[i], s) / np.polyval(den[i], s) for i in range(par.shape[0])])
    np.testing.assert_allclose(from_polys, na.plant_resp(par, w), rtol=1e-11)


def test_grid_points():
    np.testing.assert_array_equal(na.points(1.5e-11, 1e-11, 3e-11, 3), [1e-11, 1.5e-11, 3e-11])
    np.testing.assert_allclose(na.points(1.5e-11, 1e-11, 3e-11, 5), [1e-11, 1.25e-11, 1.5e-11, 2.25e-11, 3e-11])
    np.testing.assert_array_equal(na.points(1.5e-11, 1e-11, 3e-11, 1), [1.5e-11])
    assert na.plant_grid().shape == (59049, 10)
    assert na.plant_grid(["ke", "C"], 5).shape == (25, 10)


def test_chunking_does_not_change_results():
    a = na.analyze(vary=["ke", "C", "tau"], dense=300, chunk=4)
    b = na.analyze(vary=["ke", "C", "tau"], dense=300, chunk=10_000)
    for key in ("cl_max_db", "cl_min_db", "pf_max_db", "pf_min_db"):
        assert a[key] == b[key]
    assert (a["worst_m"], a["worst_m_frequency"], a["unstable_plants"]) == (b["worst_m"], b["worst_m_frequency"], b["unstable_plants"])


def test_full_grid_verdicts(full):
    # What the paper's design gives on all 59049 plants: the tracking spread is met (at 0.01 rad/s
    # only by 3e-7 dB), |F T| leaves the bounds (below Bl at 5 rad/s, above Bu at 0.01..1 rad/s),
    # and the peak |T| is 1.452 at 16.3 rad/s, over the 1.4 spec; every closed loop is stable.
    assert full["tracking_met"] is True
    assert full["within_bounds"] is False
    assert full["m_bound_met"] is False
    assert full["unstable_plants"] == 0
    assert math.isfinite(full["worst_m"]) and full["worst_m"] > 1.4
