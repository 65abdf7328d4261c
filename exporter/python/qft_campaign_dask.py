"""Runs a `qft campaign` robustness campaign on a Dask cluster: the distributed twin of the Rust
runner, with fmpy driving the exported FMUs and metrics computed independently in Python.

`qft campaign --out DIR` (or `--plan-only`) writes DIR/campaign.json (the settings), DIR/plan.csv
(one row per sampled plant: `sample,kind,ke,Ks,Kp,C,d,ma,Ai,Ao,ksp,tau`) and the FMUs under
DIR/fmus/. This program reads them, sends the samples in chunks to a `dask.distributed.Client`
(by default a LocalCluster of one single-threaded worker process per CPU; `--scheduler
tcp://host:port` to use a running cluster), closes the loop of each sample on a worker, and writes
DIR/campaign_dask.csv with the header of the Rust runner's DIR/campaign.csv:

    sample,kind,ke,Ks,Kp,C,d,ma,Ai,Ao,ksp,tau,overshoot_pct,rise_time_s,settling_time_s,steady_state_error_N

rows in sample order, numbers as Python's repr(float) (shortest round trip; `nan` for NaN).

The loop of one sample, the same as the Rust runner's so that both agree to rounding: the
controller (QftController, its default parameters = the design) and the plant (campaign.json's
`plant_fmu`) are instantiated, the plant's ten parameters are set to the sample's values,
setupExperiment(0, n dt), initialisation mode is entered and left on both. With n =
round(t_end/dt), for k = 0..n: t = k dt, y_k = plant output F; after y_n stop; else the
controller gets r = amplitude and y = y_k (one setReal), u is read at once (direct feedthrough),
the plant gets V = u, and the controller then the plant do a step (t, dt).

Metrics of y_0..y_n (t_k = k dt, r = amplitude; a negative step is measured as its mirror image,
y times the step's sign against |r|, as the Rust runner does):
  overshoot_pct         max(0, max y - r) / r * 100
  rise_time_s           t of the first y_k >= 0.9 r minus t of the first y_k >= 0.1 r (NaN: never 0.9 r)
  settling_time_s       t_{j+1}, j the last k with |y_k - r| > 0.02 r; 0 if none; NaN if j = n
  steady_state_error_N  r - y_n

Each worker process unpacks each FMU once (the FMU bytes are broadcast to the workers, so a
cluster on other machines needs no shared folder, only fmpy) and keeps its library loaded;
every sample gets fresh FMU2Slave instances.

    python qft_campaign_dask.py DIR [--scheduler tcp://host:port] [--workers N] [--chunk-size N] [--out FILE]

Exit status 0 on success, 2 (one line on stderr naming the file and the field) when
campaign.json, plan.csv or an FMU is missing or malformed, 1 when a sample fails to run.
Importable: `run_campaign(campaign_dir, client=None, scheduler=None, out=None) -> Path`.
"""

import argparse
import csv
import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

PARAMS = ("ke", "Ks", "Kp", "C", "d", "ma", "Ai", "Ao", "ksp", "tau")
PLAN_HEADER = ("sample", "kind") + PARAMS
METRICS = ("overshoot_pct", "rise_time_s", "settling_time_s", "steady_state_error_N")
HEADER = PLAN_HEADER + METRICS
KINDS = ("lhs", "vertex")
PLANT_FMUS = ("ActuatorLinear", "ActuatorNonlinear")
CONTROLLER_FMU = "QftController"
N_VERTICES = 2 ** len(PARAMS)


class CampaignError(Exception):
    """A missing or malformed campaign input; the message names the file and the field."""


class SampleError(Exception):
    """A sample whose closed loop failed to run."""


# ---------------------------------------------------------------------------------------------
# Reading the campaign folder


def _number(value, where):
    """A finite float from a JSON value (bool is not a number)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CampaignError(f"{where}: expected a number, got {json.dumps(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise CampaignError(f"{where}: expected a finite number, got {value}")
    return value


def read_settings(campaign_dir):
    """campaign.json's settings the loop needs: plant_fmu, amplitude, t_end, dt, n (steps), and
    samples/vertices when present (used to check plan.csv). Unknown keys are ignored."""
    path = Path(campaign_dir) / "campaign.json"
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CampaignError(f"{path}: missing (write it with `qft campaign --out {campaign_dir} --plan-only`)")
    except OSError as e:
        raise CampaignError(f"{path}: cannot be read ({e.strerror or e})")
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise CampaignError(f"{path}: not valid JSON ({e})")
    if not isinstance(doc, dict):
        raise CampaignError(f"{path}: expected a JSON object, got {type(doc).__name__}")
    for key in ("plant_fmu", "amplitude", "t_end", "dt"):
        if key not in doc:
            raise CampaignError(f"{path}: field `{key}` is missing")
    plant = doc["plant_fmu"]
    if plant not in PLANT_FMUS:
        raise CampaignError(f"{path}: field `plant_fmu` is {json.dumps(plant)}; allowed: {', '.join(PLANT_FMUS)}")
    amplitude = _number(doc["amplitude"], f"{path}: field `amplitude`")
    if amplitude == 0.0:
        raise CampaignError(f"{path}: field `amplitude` is 0 (the metrics are relative to it)")
    t_end = _number(doc["t_end"], f"{path}: field `t_end`")
    dt = _number(doc["dt"], f"{path}: field `dt`")
    if dt <= 0.0:
        raise CampaignError(f"{path}: field `dt` is {dt}; it must be > 0")
    if t_end <= 0.0:
        raise CampaignError(f"{path}: field `t_end` is {t_end}; it must be > 0")
    n = math.floor(t_end / dt + 0.5)  # round half away from zero, as Rust's f64::round
    if n < 1 or n > 100_000_000:
        raise CampaignError(f"{path}: fields `t_end`/`dt` give {n} steps; allowed 1..1e8")
    settings = {"plant_fmu": plant, "amplitude": amplitude, "t_end": t_end, "dt": dt, "n": n}
    if "samples" in doc:
        s = doc["samples"]
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise CampaignError(f"{path}: field `samples` is {json.dumps(s)}; expected an integer >= 0")
        settings["samples"] = s
    if "vertices" in doc:
        if not isinstance(doc["vertices"], bool):
            raise CampaignError(f"{path}: field `vertices` is {json.dumps(doc['vertices'])}; expected true or false")
        settings["vertices"] = doc["vertices"]
    return settings


def read_plan(campaign_dir, settings=None):
    """plan.csv as a list of (sample, kind, {param: value}) in sample order."""
    path = Path(campaign_dir) / "plan.csv"
    try:
        f = path.open(newline="", encoding="utf-8")
    except FileNotFoundError:
        raise CampaignError(f"{path}: missing (write it with `qft campaign --out {campaign_dir} --plan-only`)")
    except OSError as e:
        raise CampaignError(f"{path}: cannot be read ({e.strerror or e})")
    rows = []
    seen = {}
    with f:
        try:
            reader = csv.reader(f)
            header = next(reader, None)
            if header is None:
                raise CampaignError(f"{path}: empty; expected the header {','.join(PLAN_HEADER)}")
            if tuple(h.strip() for h in header) != PLAN_HEADER:
                raise CampaignError(f"{path}: line 1: header is {','.join(header)}; expected {','.join(PLAN_HEADER)}")
            for cells in reader:
                line = reader.line_num
                if not cells or all(not c.strip() for c in cells):
                    continue
                if len(cells) != len(PLAN_HEADER):
                    raise CampaignError(f"{path}: line {line}: {len(cells)} fields, expected {len(PLAN_HEADER)}")
                cells = [c.strip() for c in cells]
                try:
                    sample = int(cells[0])
                except ValueError:
                    raise CampaignError(f"{path}: line {line}: field `sample` is {cells[0]!r}, not an integer")
                if sample < 0:
                    raise CampaignError(f"{path}: line {line}: field `sample` is {sample}, must be >= 0")
                if sample in seen:
                    raise CampaignError(f"{path}: line {line}: field `sample` {sample} repeats line {seen[sample]}")
                seen[sample] = line
                kind = cells[1]
                if kind not in KINDS:
                    raise CampaignError(f"{path}: line {line}: field `kind` is {kind!r}; allowed: {', '.join(KINDS)}")
                values = {}
                for name, cell in zip(PARAMS, cells[2:]):
                    try:
                        v = float(cell)
                    except ValueError:
                        raise CampaignError(f"{path}: line {line}: field `{name}` is {cell!r}, not a number")
                    if not math.isfinite(v):
                        raise CampaignError(f"{path}: line {line}: field `{name}` is {cell}, not finite")
                    values[name] = v
                rows.append((sample, kind, values))
        except UnicodeDecodeError as e:
            raise CampaignError(f"{path}: not UTF-8 text ({e})")
        except csv.Error as e:
            raise CampaignError(f"{path}: line {reader.line_num}: {e}")
    if not rows:
        raise CampaignError(f"{path}: no samples after the header")
    rows.sort(key=lambda r: r[0])
    if settings is not None:
        n_lhs = sum(1 for r in rows if r[1] == "lhs")
        n_vertex = len(rows) - n_lhs
        if "samples" in settings and n_lhs != settings["samples"]:
            raise CampaignError(
                f"{path}: {n_lhs} rows of kind `lhs`, but campaign.json's field `samples` is {settings['samples']}"
            )
        if "vertices" in settings and n_vertex != (N_VERTICES if settings["vertices"] else 0):
            raise CampaignError(
                f"{path}: {n_vertex} rows of kind `vertex`, but campaign.json's field `vertices` is "
                f"{json.dumps(settings['vertices'])} (expected {N_VERTICES if settings['vertices'] else 0})"
            )
    return rows


def fmu_paths(campaign_dir, settings):
    """{name: path} of the controller and the plant FMU, checked to exist."""
    out = {}
    for name in (CONTROLLER_FMU, settings["plant_fmu"]):
        path = Path(campaign_dir) / "fmus" / f"{name}.fmu"
        if not path.is_file():
            raise CampaignError(f"{path}: missing (the FMUs `qft campaign` writes under DIR/fmus/; campaign.json's field `plant_fmu` is {settings['plant_fmu']!r})")
        out[name] = path
    return out


# ---------------------------------------------------------------------------------------------
# Metrics (an implementation of the definitions above, independent of the Rust one)


def metrics(y, amplitude, dt):
    """(overshoot_pct, rise_time_s, settling_time_s, steady_state_error_N) of y_0..y_n. A negative
    step is measured as its mirror image: y times the step's sign against |amplitude|; the
    steady-state error stays amplitude - y_n."""
    sign = math.copysign(1.0, amplitude)
    r = abs(amplitude)
    m = [sign * v for v in y]
    n = len(y) - 1
    overshoot = max(0.0, max(m) - r) / r * 100.0
    k10 = next((k for k, v in enumerate(m) if v >= 0.1 * r), None)
    k90 = next((k for k, v in enumerate(m) if v >= 0.9 * r), None)
    rise = math.nan if k90 is None else k90 * dt - k10 * dt  # k10 <= k90 exists whenever k90 does
    band = 0.02 * r
    j = next((k for k in range(n, -1, -1) if abs(m[k] - r) > band), None)
    if j is None:
        settling = 0.0
    elif j == n:
        settling = math.nan
    else:
        settling = (j + 1) * dt
    return overshoot, rise, settling, amplitude - y[n]


# ---------------------------------------------------------------------------------------------
# Worker side. Everything a worker keeps between tasks lives in a module registered in
# sys.modules under a fixed name, so the cache survives whether this file is imported by the
# worker or (as with a remote cluster) shipped to it by value with each task.

_CACHE_MODULE = "_qft_campaign_worker_cache"


def _worker_cache():
    import types

    mod = sys.modules.get(_CACHE_MODULE)
    if mod is None:
        mod = types.ModuleType(_CACHE_MODULE)
        mod.fmus = {}
        sys.modules[_CACHE_MODULE] = mod
    return mod.fmus


def _prepared(digest, blob):
    """The FMU of these bytes unpacked in this process (once): a dict with the unzip folder,
    the model description and value references; its library stays loaded (a ctypes handle held
    here keeps fmpy's per-instance dlclose from unloading it between samples)."""
    cache = _worker_cache()
    if digest not in cache:
        import atexit
        import ctypes
        import shutil
        import tempfile

        import fmpy
        from fmpy import platform, sharedLibraryExtension

        tmp = tempfile.mkdtemp(prefix="qft-campaign-")
        atexit.register(shutil.rmtree, tmp, ignore_errors=True)
        fmu_file = os.path.join(tmp, "model.fmu")
        with open(fmu_file, "wb") as f:
            f.write(blob)
        unzipdir = fmpy.extract(fmu_file, unzipdir=os.path.join(tmp, "unzipped"))
        md = fmpy.read_model_description(fmu_file)
        mid = md.coSimulation.modelIdentifier
        lib = os.path.join(unzipdir, "binaries", platform, mid + sharedLibraryExtension)
        cache[digest] = {
            "unzipdir": unzipdir,
            "guid": md.guid,
            "model_identifier": mid,
            "vr": {v.name: v.valueReference for v in md.modelVariables},
            "lib": ctypes.CDLL(lib),
        }
    return cache[digest]


def _callbacks(messages):
    """fmi2CallbackFunctions whose logger appends (status, message) to `messages` (fmpy's
    native proxy formats the printf arguments)."""
    from ctypes import byref

    from fmpy.fmi1 import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.logging import addLoggerProxy

    def log(env, instance, status, category, message):
        messages.append((status, message.decode("utf-8", "replace")))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(log)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    addLoggerProxy(byref(cb))
    return cb


def _slave(fmu, name, messages):
    from fmpy.fmi2 import FMU2Slave

    s = FMU2Slave(
        guid=fmu["guid"],
        unzipDirectory=fmu["unzipdir"],
        modelIdentifier=fmu["model_identifier"],
        instanceName=name,
    )
    s.instantiate(callbacks=_callbacks(messages), loggingOn=False)
    return s


def simulate(controller, plant, values, amplitude, t_end, dt, n, name="sample", messages=None):
    """The closed loop of one sample on prepared FMUs; returns y_0..y_n (plant output F).
    What the FMUs log goes to `messages` as (status, text)."""
    from ctypes import c_double, c_uint

    messages = [] if messages is None else messages
    cvr, pvr = controller["vr"], plant["vr"]
    c = _slave(controller, f"{name}-controller", messages)
    try:
        p = _slave(plant, f"{name}-plant", messages)
    except BaseException:
        c.freeInstance()
        raise
    try:
        names = list(PARAMS)
        p.setReal([pvr[k] for k in names], [float(values[k]) for k in names])
        for s in (c, p):
            # The run ends at n dt, the last communication point (t_end rounded to whole steps).
            s.setupExperiment(startTime=0.0, stopTime=n * dt)
            s.enterInitializationMode()
            s.exitInitializationMode()
        # Preallocated arrays and fmpy's checked low-level calls: the loop costs little more
        # than the FMU's own work.
        vr_F = (c_uint * 1)(pvr["F"])
        vr_V = (c_uint * 1)(pvr["V"])
        vr_ry = (c_uint * 2)(cvr["r"], cvr["y"])
        vr_u = (c_uint * 1)(cvr["u"])
        buf = (c_double * 1)()
        ry = (c_double * 2)(amplitude, 0.0)
        c_get, c_set, c_step = c.fmi2GetReal, c.fmi2SetReal, c.fmi2DoStep
        p_get, p_set, p_step = p.fmi2GetReal, p.fmi2SetReal, p.fmi2DoStep
        cc, pc = c.component, p.component
        y = []
        for k in range(n + 1):
            t = k * dt
            p_get(pc, vr_F, 1, buf)
            yk = buf[0]
            y.append(yk)
            if k == n:
                break
            ry[1] = yk
            c_set(cc, vr_ry, 2, ry)
            c_get(cc, vr_u, 1, buf)
            p_set(pc, vr_V, 1, buf)
            c_step(cc, t, dt, 1)
            p_step(pc, t, dt, 1)
        for s in (c, p):
            s.terminate()
    finally:
        for s in (p, c):
            try:
                s.fmi2FreeInstance(s.component)
            except Exception:
                pass
            try:
                s.freeLibrary()
            except Exception:
                pass
    return y


def run_chunk(controller_digest, controller_blob, plant_digest, plant_blob, settings, rows):
    """Runs a chunk of samples on this worker: [(sample, kind, values, metrics), ...]."""
    controller = _prepared(controller_digest, controller_blob)
    plant = _prepared(plant_digest, plant_blob)
    out = []
    for sample, kind, values in rows:
        messages = []
        try:
            y = simulate(
                controller, plant, values, settings["amplitude"], settings["t_end"], settings["dt"], settings["n"],
                name=f"sample{sample}", messages=messages,
            )
        except Exception as e:
            said = "; ".join(m for status, m in messages if status >= 3)  # fmi2Error, fmi2Fatal
            raise RuntimeError(
                f"sample {sample} ({settings['plant_fmu']}): {e}" + (f" (the FMU says: {said})" if said else "")
            ) from None
        out.append((sample, kind, values, metrics(y, settings["amplitude"], settings["dt"])))
    return out


# ---------------------------------------------------------------------------------------------
# Client side


def _chunks(rows, size):
    return [rows[i : i + size] for i in range(0, len(rows), size)]


def default_chunk_size(n_rows, n_workers):
    """About four chunks per worker (load balance) and at most 64 samples per chunk, so the
    per-task overhead (milliseconds) stays small against a chunk's run time (seconds)."""
    return max(1, min(64, math.ceil(n_rows / (4 * max(1, n_workers)))))


def write_csv(path, results):
    tmp = Path(str(path) + ".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(HEADER)
        for sample, kind, values, m in results:
            w.writerow([str(sample), kind] + [repr(float(values[k])) for k in PARAMS] + [repr(float(x)) for x in m])
    os.replace(tmp, path)


def run_campaign(campaign_dir, client=None, scheduler=None, out=None, workers=None, chunk_size=None, progress=True):
    """Runs the campaign in `campaign_dir` and writes its results CSV; returns the CSV's path
    (default campaign_dir/campaign_dask.csv).

    `client`: a dask.distributed.Client to use; else `scheduler` (an address such as
    tcp://127.0.0.1:8786) to connect to; else a LocalCluster of `workers` (default: the CPU
    count) single-threaded worker processes, closed at the end. Raises CampaignError on a
    malformed campaign folder, SampleError when a sample fails."""
    campaign_dir = Path(campaign_dir)
    settings = read_settings(campaign_dir)
    rows = read_plan(campaign_dir, settings)
    paths = fmu_paths(campaign_dir, settings)
    out = Path(out) if out is not None else campaign_dir / "campaign_dask.csv"
    blobs = {name: p.read_bytes() for name, p in paths.items()}
    digests = {name: hashlib.sha256(b).hexdigest() for name, b in blobs.items()}

    from dask.distributed import Client, LocalCluster, as_completed

    # Ship this module's functions by value, so that workers that cannot import it (a cluster
    # started elsewhere) run them all the same.
    if __name__ in sys.modules and __name__ != "__main__":
        import cloudpickle

        try:
            cloudpickle.register_pickle_by_value(sys.modules[__name__])
        except ValueError:
            pass

    own = []
    try:
        if client is None:
            if scheduler is not None:
                client = Client(scheduler, timeout="30s")
            else:
                cluster = LocalCluster(
                    n_workers=workers or os.cpu_count() or 1,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=":0",
                )
                own.append(cluster)
                client = Client(cluster)
            own.insert(0, client)
        n_workers = max(1, sum(client.nthreads().values()))
        size = chunk_size or default_chunk_size(len(rows), n_workers)
        chunks = _chunks(rows, size)
        start = time.perf_counter()
        c_blob = client.scatter(blobs[CONTROLLER_FMU], broadcast=True, hash=False)
        p_blob = client.scatter(blobs[settings["plant_fmu"]], broadcast=True, hash=False)
        futures = [
            client.submit(
                run_chunk, digests[CONTROLLER_FMU], c_blob, digests[settings["plant_fmu"]], p_blob, settings, chunk,
                key=f"qft-campaign-chunk-{i}-{digests[settings['plant_fmu']][:8]}-{time.time_ns()}",
                pure=False,
            )
            for i, chunk in enumerate(chunks)
        ]
        results, done = [], 0
        for fut in as_completed(futures):
            try:
                part = fut.result()
            except Exception as e:
                # The worker's exception comes back as whatever class it unpickles to: name it here.
                for f in futures:
                    f.cancel()
                raise SampleError(str(e) or type(e).__name__) from None
            results.extend(part)
            done += len(part)
            if progress:
                first, last = part[0][0], part[-1][0]
                print(
                    f"chunk of samples {first}..{last} done: {done}/{len(rows)} samples, "
                    f"{time.perf_counter() - start:.1f} s",
                    file=sys.stderr,
                    flush=True,
                )
        results.sort(key=lambda r: r[0])
        write_csv(out, results)
    finally:
        for x in own:
            x.close()
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(
        description="Runs a `qft campaign` folder (campaign.json, plan.csv, fmus/) on a Dask cluster with fmpy "
        "and writes campaign_dask.csv.",
    )
    ap.add_argument("campaign_dir", metavar="DIR", help="the folder `qft campaign --out DIR` wrote")
    ap.add_argument("--scheduler", metavar="ADDRESS", help="a running scheduler (tcp://host:port); default: a LocalCluster")
    ap.add_argument("--workers", type=int, metavar="N", help="LocalCluster worker processes (default: the CPU count)")
    ap.add_argument("--chunk-size", type=int, metavar="N", help="samples per task (default: about 4 tasks per worker, at most 64)")
    ap.add_argument("--out", metavar="FILE", help="results CSV (default: DIR/campaign_dask.csv)")
    ap.add_argument("--quiet", action="store_true", help="no progress lines")
    a = ap.parse_args(argv)
    if a.workers is not None and a.workers < 1:
        ap.error("--workers must be >= 1")
    if a.chunk_size is not None and a.chunk_size < 1:
        ap.error("--chunk-size must be >= 1")
    if a.scheduler is not None and a.workers is not None:
        ap.error("--workers applies to the LocalCluster only, not with --scheduler")
    try:
        path = run_campaign(
            a.campaign_dir, scheduler=a.scheduler, out=a.out, workers=a.workers, chunk_size=a.chunk_size,
            progress=not a.quiet,
        )
    except CampaignError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except SampleError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except OSError as e:
        # e.g. the scheduler cannot be reached, or the output cannot be written
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
