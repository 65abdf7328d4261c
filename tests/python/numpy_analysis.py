#!/usr/bin/env python3
"""Independent numpy reference for `qft analyze` (robust QFT analysis of the hydraulic actuator).

This file shares no code with the Rust workspace. It is written the way a numpy /
python-control user would write the analysis: transfer functions as coefficient arrays in
descending powers of s (python-control order), frequency responses evaluated with vectorised
numpy over the plant grid, processed in chunks of plants (256 by default: 256 x 2000 complex
values are 8 MB per array, so memory stays far below 2 GB - about 0.3 GB resident for the full
3^10 = 59049-plant grid with 2000 dense frequencies - and small chunks run faster than large
ones because the temporaries stay in cache and are not page-faulted in afresh each time).

Definitions (see /work/shared/DESIGN.md and the paper, section IV):

    G(s) = ksp/(tau s + 1) * Ks ke (Ai + Ao) / ((Kp + C s)(ma s^2 + d s + ke) + (Ai^2 + Ao^2) s)
    L = G K,  T = L / (1 + L)

Outputs of :func:`analyze` (per-frequency values are lists in the order of ``frequencies``):

    cl_max_db, cl_min_db    max / min over plants of 20 log10 |T(j w_i)|
    spread_db               cl_max_db - cl_min_db
    allowed_db              |Bu|dB - |Bl|dB
    tracking_met            spread_db <= allowed_db at every design frequency
    pf_max_db, pf_min_db    max / min over plants of 20 log10 |F T|
    within_bounds           |Bl|dB <= |F T|dB <= |Bu|dB for every plant and design frequency
    worst_m                 max over plants and dense frequencies of |T|
    worst_m_frequency       the dense frequency where it occurs
    m_bound_met             worst_m <= m (1.4 for the paper's specs)
    unstable_plants         plants whose closed-loop polynomial den_G den_K + num_G num_K has a
                            root with real part >= 0 (batched companion-matrix eigenvalues)
    crossover_rad_s         nominal plant: lowest frequency where |L| falls through 1
    bandwidth_rad_s         nominal plant: lowest frequency where 20 log10 |T| falls through
                            -3 dB (exactly -3.0 dB, not -3.0103 = 10 log10(1/2))
    plants, frequencies

For each weighted spec present in the design's specs (``sensitivity``, ``input_disturbance``,
``control_effort``: ``{"weight": {"num", "den"}, "from", "to"}``), one more key of that name,
checking X = 1/(1+L), G/(1+L) (N/V) or K/(1+L) (V/N) against |W(j w)| on its checked frequencies
(the dense ones and the design ones with from <= w <= to, and from and to themselves, ascending,
without duplicates):

    frequencies             the checked frequencies
    max                     max over plants of |X| at each
    limit                   |W| at each
    worst                   max over plants of |X| where max|X| / |W| is largest
    frequency               that frequency (the lowest one on a tie)
    limit_at_worst          |W| there
    met                     max|X| <= |W| at every checked frequency
    from, to                the spec's range

Extra keys (diagnostics, not part of the Rust command's contract): ``bu_db``, ``bl_db``,
``max_pole_real``, ``template`` (plant template at w = 5 rad/s over the analysed grid: gain dB
min/max, phase deg min/max with phase in (-360, 0]), ``dense``, ``vary``, ``points``.

CLI:  python tests/python/numpy_analysis.py [--vary ke,Ks,...] [--points N] [--dense N]
                                            [--design FILE.json] [--plant FILE.toml] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

# --------------------------------------------------------------------------------------------
# Plant: Table 1 in SI units (nominal, min, max); the paper's table swaps the units of Ks, Kp.
# --------------------------------------------------------------------------------------------
PARAMS = ("ke", "Ks", "Kp", "C", "d", "ma", "Ai", "Ao", "ksp", "tau")
ALL = PARAMS

PAPER_PLANT = {
    "ke": (75e3, 50e3, 100e3),
    "Ks": (0.375, 0.25, 0.5),
    "Kp": (2.5e-12, 0.0, 5e-12),
    "C": (1.5e-11, 1e-11, 3e-11),
    "d": (700.0, 600.0, 800.0),
    "ma": (20.0, 19.9, 20.1),
    "Ai": (0.00203, 0.00193, 0.00213),
    "Ao": (0.00152, 0.00144, 0.00160),
    "ksp": (0.0012, 0.0011, 0.0013),
    "tau": (0.035, 0.030, 0.040),
}

UNITS = {
    "ke": "N/m",
    "Ks": "m2/s",
    "Kp": "m3/(Pa.s)",
    "C": "m3/Pa",
    "d": "N.s/m",
    "ma": "kg",
    "Ai": "m2",
    "Ao": "m2",
    "ksp": "m/V",
    "tau": "s",
}

DESIGN_FREQUENCIES = [0.01, 0.05, 0.1, 0.5, 1.0, 5.0, 10.0, 50.0, 70.0, 100.0]
TEMPLATE_FREQUENCY = 5.0
# The weighted specs a design's specs may hold, in the order they are reported.
WEIGHTED_SPECS = ("sensitivity", "input_disturbance", "control_effort")

# Paper values used by the sanity checks (Table 2: |Bu|, |Bl| dB; Table 3: max / min |T| dB
# with ke, Ks, Kp, C, d varied over {min, nominal, max}, the other five at nominal).
PAPER_TABLE2_BU_DB = [0.0000, 0.0003, 0.0013, 0.0300, 0.1030, -1.0882, -6.1353, -30.1052, -35.8489, -41.9907]
PAPER_TABLE2_BL_DB = [0.0000, -0.0004, -0.0018, -0.0437, -0.1733, -3.8959, -14.0514, -55.7940, -65.5845, -76.4891]
PAPER_TABLE3_MAX_DB = [0.0000, 0.0008, 0.0032, 0.0777, 0.2796, 2.2479, 2.7065, -4.7396, -8.3369, -7.1198]
PAPER_TABLE3_MIN_DB = [0.0000, 0.0002, 0.0007, 0.0177, 0.0631, 0.5656, 1.3864, -17.7778, -21.1456, -23.9876]
PAPER_TABLE3_VARY = ("ke", "Ks", "Kp", "C", "d")
PAPER_TEMPLATE_5 = {"gain_db_min": 61.37, "gain_db_max": 76.09, "phase_deg_min": -102.25, "phase_deg_max": -97.94}


def pmul(*polys):
    """Product of polynomials given in descending powers of s."""
    out = np.array([1.0])
    for p in polys:
        out = np.polymul(out, np.asarray(p, dtype=float))
    return out


def paper_design() -> dict:
    """The paper's K(s), F(s) and specs in the design-JSON layout (descending powers of s)."""
    z = 20.08 + 145.74j
    p = 4.52 + 2.09j
    # (1 + s/z)(1 + s/conj z) = s^2/|z|^2 + 2 Re(z)/|z|^2 s + 1
    quad = lambda r: [1.0 / abs(r) ** 2, 2.0 * r.real / abs(r) ** 2, 1.0]  # noqa: E731
    return {
        "controller": {
            "num": pmul([4.9778e-5, 0.002, 0.004], [0.0623, 1.0]).tolist(),
            "den": pmul([1.0, 0.0], [1.0 / 130.0, 1.0], [0.1295, 1.0]).tolist(),
        },
        "prefilter": {
            "num": pmul([1.0 / 16.25, 1.0], quad(z)).tolist(),
            "den": pmul([1.0 / 104.36, 1.0], quad(p)).tolist(),
        },
        "specs": {
            "frequencies": list(DESIGN_FREQUENCIES),
            "upper": {
                "num": [1.0 / 2.8, 1.0],
                "den": pmul([1.0 / 4.0, 1.0], [1.0 / 7.0, 1.0], [1.0 / 8.0, 1.0]).tolist(),
            },
            "lower": {
                "num": [1.0],
                "den": pmul([1.0 / 4.8, 1.0], [1.0 / 80.0, 1.0], [1.0 / 50.0, 9.6 / 50.0, 1.0]).tolist(),
            },
            "m": 1.4,
        },
    }


def load_design(path: str) -> dict:
    with open(path) as f:
        return json.load(f)


def load_plant(path: str) -> dict:
    """Reads the plant TOML format (one table per parameter: nominal, min, max, unit)."""
    import tomllib

    with open(path, "rb") as f:
        t = tomllib.load(f)
    return {name: (float(t[name]["nominal"]), float(t[name]["min"]), float(t[name]["max"])) for name in PARAMS}


def plant_toml(plant: dict | None = None, **overrides) -> str:
    """Writes the plant TOML format; ``overrides`` maps a name to a (nominal, min, max) tuple."""
    plant = dict(plant or PAPER_PLANT)
    plant.update(overrides)
    out = []
    for name in PARAMS:
        nom, lo, hi = plant[name]
        out.append(f'[{name}]\nnominal = {nom!r}\nmin = {lo!r}\nmax = {hi!r}\nunit = "{UNITS[name]}"\n')
    return "\n".join(out)


# --------------------------------------------------------------------------------------------
# Grid
# --------------------------------------------------------------------------------------------
def points(nominal: float, lo: float, hi: float, n: int) -> np.ndarray:
    """n values over [lo, hi]. n = 1: the nominal. n odd: lo, nominal and hi always included,
    evenly spaced on each side of the nominal (n = 3 is {min, nominal, max}; the nominal is not
    the midpoint for C). n even: evenly spaced from lo to hi."""
    if n == 1:
        return np.array([nominal])
    if n % 2 == 0:
        return np.linspace(lo, hi, n)
    h = n // 2
    return np.concatenate([np.linspace(lo, nominal, h + 1)[:-1], np.linspace(nominal, hi, h + 1)])


def plant_grid(vary=ALL, n_points: int = 3, plant: dict | None = None) -> np.ndarray:
    """(P, 10) array of plant parameters, columns in PARAMS order."""
    plant = plant or PAPER_PLANT
    vary = set(vary)
    unknown = vary - set(PARAMS)
    if unknown:
        raise ValueError(f"unknown parameter(s) {sorted(unknown)}; allowed: {', '.join(PARAMS)}")
    axes = [points(*plant[p], n_points) if p in vary else np.array([plant[p][0]]) for p in PARAMS]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def nominal_params(plant: dict | None = None) -> np.ndarray:
    plant = plant or PAPER_PLANT
    return np.array([[plant[p][0] for p in PARAMS]])


# --------------------------------------------------------------------------------------------
# Frequency responses
# --------------------------------------------------------------------------------------------
def tf_resp(tf: dict, w) -> np.ndarray:
    s = 1j * np.asarray(w, dtype=float)
    return np.polyval(tf["num"], s) / np.polyval(tf["den"], s)


def plant_resp(par: np.ndarray, w) -> np.ndarray:
    """G(j w) for plants par (P, 10) and frequencies w (F,): (P, F) complex."""
    ke, Ks, Kp, C, d, ma, Ai, Ao, ksp, tau = (par[:, i : i + 1] for i in range(10))
    w = np.asarray(w, dtype=float)[None, :]
    s = 1j * w
    s2 = -(w * w)  # s^2 on the imaginary axis, real (avoids a slow complex power)
    act = (Kp + C * s) * (ma * s2 + d * s + ke) + (Ai**2 + Ao**2) * s
    return (ksp * Ks * ke * (Ai + Ao)) / ((tau * s + 1.0) * act)


def plant_polys(par: np.ndarray):
    """num_G (P, 1) and den_G (P, 5) coefficients, descending powers of s."""
    ke, Ks, Kp, C, d, ma, Ai, Ao, ksp, tau = (par[:, i] for i in range(10))
    a2 = Ai**2 + Ao**2
    cubic = np.stack([C * ma, C * d + Kp * ma, C * ke + Kp * d + a2, Kp * ke], axis=1)
    lag = np.stack([tau, np.ones_like(tau)], axis=1)
    den = batch_polymul(lag, cubic)
    num = (ksp * Ks * ke * (Ai + Ao))[:, None]
    return num, den


def batch_polymul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise product of polynomial coefficient arrays (P, m) x (P or 1, n) -> (P, m + n - 1)."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    rows = max(a.shape[0], b.shape[0])
    out = np.zeros((rows, a.shape[1] + b.shape[1] - 1))
    for j in range(b.shape[1]):
        out[:, j : j + a.shape[1]] += a * b[:, j : j + 1]
    return out


def closed_loop_poles(par: np.ndarray, controller: dict) -> np.ndarray:
    """Roots of den_G den_K + num_G num_K for every plant: (P, n) complex, via the eigenvalues
    of batched companion matrices (what numpy.roots does one polynomial at a time)."""
    num_g, den_g = plant_polys(par)
    num_k = np.asarray(controller["num"], dtype=float)[None, :]
    den_k = np.asarray(controller["den"], dtype=float)[None, :]
    a = batch_polymul(den_g, den_k)
    b = batch_polymul(num_g, num_k)
    width = max(a.shape[1], b.shape[1])
    char = np.zeros((par.shape[0], width))
    char[:, width - a.shape[1] :] += a
    char[:, width - b.shape[1] :] += b
    # strip leading zero columns (common to all rows), then normalise to monic
    while width > 1 and np.all(char[:, 0] == 0.0):
        char = char[:, 1:]
        width -= 1
    n = width - 1
    if n == 0:
        return np.zeros((par.shape[0], 0), dtype=complex)
    comp = np.zeros((par.shape[0], n, n))
    comp[:, 0, :] = -char[:, 1:] / char[:, :1]
    if n > 1:
        comp[:, np.arange(1, n), np.arange(n - 1)] = 1.0
    return np.linalg.eigvals(comp)


def db(x):
    return 20.0 * np.log10(np.abs(x))


def _first_fall(f, w_grid, level):
    """Lowest frequency where f(w) falls through `level` (f above, then at or below), searched on
    w_grid and refined by bisection in log w to machine precision. None if it never does."""
    vals = f(w_grid)
    above = vals > level
    idx = np.nonzero(above[:-1] & ~above[1:])[0]
    if idx.size == 0:
        return None
    lo, hi = math.log(w_grid[idx[0]]), math.log(w_grid[idx[0] + 1])
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if f(np.array([math.exp(mid)]))[0] > level:
            lo = mid
        else:
            hi = mid
    return math.exp(0.5 * (lo + hi))


def _phase_deg(g):
    """Phase in degrees wrapped to (-360, 0]."""
    ph = np.degrees(np.angle(g))
    return np.where(ph > 0.0, ph - 360.0, ph)


# --------------------------------------------------------------------------------------------
# Analysis
# --------------------------------------------------------------------------------------------
def _weighted_result(spec: dict, w: np.ndarray, x_max: np.ndarray, n_shared: int) -> dict:
    """The check of one weighted spec from max over plants of |X| (`x_max`) at the frequencies `w`
    (any order, repeats allowed; the first `n_shared` are every spec's, the rest range ends):
    the shared ones in from <= w <= to and the spec's own ends, sorted, duplicates dropped."""
    lo, hi = float(spec["from"]), float(spec["to"])
    shared = np.arange(w.size) < n_shared
    keep = (w >= lo) & (w <= hi) & (shared | (w == lo) | (w == hi))
    w_checked, first = np.unique(w[keep], return_index=True)
    x = x_max[keep][first]
    limit = np.abs(tf_resp(spec["weight"], w_checked))
    i = int(np.argmax(x / limit))
    return {
        "worst": float(x[i]),
        "frequency": float(w_checked[i]),
        "limit_at_worst": float(limit[i]),
        "met": bool(np.all(x <= limit)),
        "from": lo,
        "to": hi,
        "frequencies": w_checked.tolist(),
        "max": x.tolist(),
        "limit": limit.tolist(),
    }


def analyze(vary=ALL, points=3, dense=2000, plant=None, design=None, chunk=256) -> dict:
    """Robust analysis of `design` (default: the paper's) on the grid of `plant` (default: the
    paper's Table 1) with the parameters in `vary` at `points` values each."""
    n_points = points
    if isinstance(vary, str):
        vary = [v.strip() for v in vary.split(",")]
    vary = list(vary)
    plant = plant or PAPER_PLANT
    design = design or paper_design()
    K = design["controller"]
    F = design["prefilter"]
    specs = design["specs"]
    m_max = float(specs.get("m", 1.4))
    wd = np.asarray(specs["frequencies"], dtype=float)
    w_dense = np.logspace(-2.0, 3.0, dense)

    par = plant_grid(vary, n_points, plant)
    n_plants = par.shape[0]

    k_d = tf_resp(K, wd)
    f_d = tf_resp(F, wd)
    bu_db = db(tf_resp(specs["upper"], wd))
    bl_db = db(tf_resp(specs["lower"], wd))
    k_dense = tf_resp(K, w_dense)
    weighted = [key for key in WEIGHTED_SPECS if key in specs]
    # max over plants of |S| and |G S| at w_all: the dense frequencies, the design ones, then the
    # ends of each weighted spec's range (each spec checks its own ends only)
    ends = np.array([float(specs[key][end]) for key in weighted for end in ("from", "to")])
    w_all = np.concatenate([w_dense, wd, ends])
    k_all = np.concatenate([k_dense, k_d, tf_resp(K, ends)])
    n_shared = w_dense.size + wd.size
    s_max = np.zeros(w_all.size)
    gs_max = np.zeros(w_all.size)

    cl_max = np.full(wd.shape, -np.inf)
    cl_min = np.full(wd.shape, np.inf)
    pf_max = np.full(wd.shape, -np.inf)
    pf_min = np.full(wd.shape, np.inf)
    worst_m, worst_w = -np.inf, float("nan")
    unstable = 0
    max_pole_real = -np.inf
    tmpl = [np.inf, -np.inf, np.inf, -np.inf]

    for start in range(0, n_plants, chunk):
        p = par[start : start + chunk]
        # design frequencies
        g_d = plant_resp(p, wd)
        L = g_d * k_d
        T = L / (1.0 + L)
        t_db = db(T)
        ft_db = db(f_d * T)
        cl_max = np.maximum(cl_max, t_db.max(axis=0))
        cl_min = np.minimum(cl_min, t_db.min(axis=0))
        pf_max = np.maximum(pf_max, ft_db.max(axis=0))
        pf_min = np.minimum(pf_min, ft_db.min(axis=0))
        # dense grid: peak |T|
        g_dense = plant_resp(p, w_dense)
        L = g_dense * k_dense
        mag = np.abs(L / (1.0 + L))
        i = int(np.argmax(mag))
        if mag.flat[i] > worst_m:
            worst_m = float(mag.flat[i])
            worst_w = float(w_dense[i % dense])
        del L, mag
        if weighted:
            g = np.concatenate([g_dense, g_d, plant_resp(p, ends)], axis=1)
            return_diff = np.abs(1.0 + g * k_all)  # |1 + L| = 1 / |S|
            s_max = np.maximum(s_max, 1.0 / return_diff.min(axis=0))
            gs_max = np.maximum(gs_max, (np.abs(g) / return_diff).max(axis=0))
            del g, return_diff
        del g_dense
        # closed-loop poles
        poles = closed_loop_poles(p, K)
        re = poles.real.max(axis=1)
        unstable += int(np.count_nonzero(re >= 0.0))
        max_pole_real = max(max_pole_real, float(re.max()))
        # template at 5 rad/s
        g5 = plant_resp(p, [TEMPLATE_FREQUENCY])[:, 0]
        g_db, g_ph = db(g5), _phase_deg(g5)
        tmpl = [min(tmpl[0], g_db.min()), max(tmpl[1], g_db.max()), min(tmpl[2], g_ph.min()), max(tmpl[3], g_ph.max())]

    spread = cl_max - cl_min
    allowed = bu_db - bl_db

    nom = nominal_params(plant)
    L_nom = lambda w: plant_resp(nom, w)[0] * tf_resp(K, w)  # noqa: E731
    crossover = _first_fall(lambda w: db(L_nom(w)), w_dense, 0.0)
    bandwidth = _first_fall(lambda w: db(L_nom(w) / (1.0 + L_nom(w))), w_dense, -3.0)

    # K does not depend on the plant: max over plants of |K S| is |K| max |S|.
    x_max = {"sensitivity": s_max, "input_disturbance": gs_max, "control_effort": np.abs(k_all) * s_max}
    weighted_results = {key: _weighted_result(specs[key], w_all, x_max[key], n_shared) for key in weighted}

    return {
        "frequencies": wd.tolist(),
        "cl_max_db": cl_max.tolist(),
        "cl_min_db": cl_min.tolist(),
        "spread_db": spread.tolist(),
        "allowed_db": allowed.tolist(),
        "tracking_met": bool(np.all(spread <= allowed)),
        "pf_max_db": pf_max.tolist(),
        "pf_min_db": pf_min.tolist(),
        "within_bounds": bool(np.all(pf_max <= bu_db) and np.all(pf_min >= bl_db)),
        "worst_m": worst_m,
        "worst_m_frequency": worst_w,
        "m_bound_met": bool(worst_m <= m_max),
        "unstable_plants": unstable,
        "crossover_rad_s": crossover,
        "bandwidth_rad_s": bandwidth,
        "plants": n_plants,
        # diagnostics
        "bu_db": bu_db.tolist(),
        "bl_db": bl_db.tolist(),
        "max_pole_real": max_pole_real,
        "template": {
            "frequency": TEMPLATE_FREQUENCY,
            "gain_db_min": float(tmpl[0]),
            "gain_db_max": float(tmpl[1]),
            "phase_deg_min": float(tmpl[2]),
            "phase_deg_max": float(tmpl[3]),
        },
        "dense": dense,
        "vary": vary,
        "points": n_points,
        **weighted_results,
    }


def _print_table(r: dict) -> None:
    print(f"plants {r['plants']}  varied {','.join(r['vary'])}  points {r['points']}  dense {r['dense']}")
    print(f"{'w rad/s':>8} {'Bu dB':>9} {'Bl dB':>9} {'Tmax dB':>9} {'Tmin dB':>9} {'spread':>8} {'allowed':>8} {'FTmax':>9} {'FTmin':>9}")
    for i, w in enumerate(r["frequencies"]):
        print(
            f"{w:8.2f} {r['bu_db'][i]:9.4f} {r['bl_db'][i]:9.4f} {r['cl_max_db'][i]:9.4f} {r['cl_min_db'][i]:9.4f} "
            f"{r['spread_db'][i]:8.4f} {r['allowed_db'][i]:8.4f} {r['pf_max_db'][i]:9.4f} {r['pf_min_db'][i]:9.4f}"
        )
    t = r["template"]
    print(f"tracking_met {r['tracking_met']}  within_bounds {r['within_bounds']}  m_bound_met {r['m_bound_met']}")
    print(f"worst |T| {r['worst_m']:.9f} at {r['worst_m_frequency']:.6g} rad/s; unstable plants {r['unstable_plants']} (max pole real part {r['max_pole_real']:.6g})")
    print(f"nominal crossover {r['crossover_rad_s']:.6f} rad/s, -3 dB bandwidth {r['bandwidth_rad_s']:.6f} rad/s")
    print(
        f"template at {t['frequency']} rad/s: {t['gain_db_min']:.4f}..{t['gain_db_max']:.4f} dB, "
        f"{t['phase_deg_min']:.4f}..{t['phase_deg_max']:.4f} deg"
    )
    for key in WEIGHTED_SPECS:
        if key in r:
            x = r[key]
            print(
                f"{key} ({x['from']:g}..{x['to']:g} rad/s): worst {x['worst']:.9g} at {x['frequency']:.6g} rad/s, "
                f"limit there {x['limit_at_worst']:.9g}, met {x['met']}"
            )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vary", default=",".join(ALL), help="comma-separated parameters to vary (default: all ten)")
    ap.add_argument("--points", type=int, default=3)
    ap.add_argument("--dense", type=int, default=2000)
    ap.add_argument("--design", help="design JSON (default: the paper's K, F and specs)")
    ap.add_argument("--plant", help="plant TOML (default: Table 1)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    a = ap.parse_args(argv)
    vary = [v.strip() for v in a.vary.split(",")]
    bad = [v for v in vary if v not in PARAMS]
    if bad:
        print(f"error: unknown parameter(s) {', '.join(bad)}; allowed: {', '.join(PARAMS)}", file=sys.stderr)
        return 2
    r = analyze(
        vary=vary,
        points=a.points,
        dense=a.dense,
        plant=load_plant(a.plant) if a.plant else None,
        design=load_design(a.design) if a.design else None,
    )
    if a.json:
        print(json.dumps(r))
    else:
        _print_table(r)
    return 0


if __name__ == "__main__":
    sys.exit(main())
