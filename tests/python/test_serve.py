"""`qft serve` as a user meets it: the server started on a free port, its JSON API against the
command line (the same analysis, design, prefilter and step, key for key), the requests it
refuses (400 naming the field, 413 above the body limit, exports outside --out), a fuzz of the
request bodies that must never bring it down, Ctrl-C, and the page driven in headless Chromium
(selenium with Debian's chromium-driver): drawn, edited, designed automatically and exported,
the exported FMUs validated by fmpy. The page's screenshot is kept as
target/test-artifacts/serve.png.
"""

import json
import random
import re
import shutil
import signal
import subprocess
import time
import urllib.error
import urllib.request

import pytest

import fmu_support as fs
import screenshots

import hydraulic_qft as h

ARTIFACTS = fs.REPO / "target" / "test-artifacts"


class Server:
    """`qft serve --port 0 --out OUT`, its address read from what it prints."""

    def __init__(self, out):
        self.out = out
        self.process = subprocess.Popen([str(fs.qft_path()), "serve", "--port", "0", "--out", str(out)],
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.process.stdout.readline()
        match = re.search(r"http://(127\.0\.0\.1:\d+)/", line)
        assert match, f"qft serve printed {line!r}; stderr: {self.process.stderr.read() if not line else ''}"
        self.url = f"http://{match[1]}"

    def request(self, path, body=None, raw=None):
        """(status, answer JSON or text) of GET `path`, or POST of `body` (JSON) or `raw` bytes."""
        data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
        req = urllib.request.Request(self.url + path, data=data, method="GET" if data is None else "POST")
        try:
            with urllib.request.urlopen(req, timeout=300) as r:
                status, text = r.status, r.read().decode()
        except urllib.error.HTTPError as e:
            status, text = e.code, e.read().decode()
        try:
            return status, json.loads(text)
        except json.JSONDecodeError:
            return status, text

    def stop(self):
        self.process.send_signal(signal.SIGINT)
        return self.process.wait(timeout=30)


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    s = Server(tmp_path_factory.mktemp("serve") / "out")
    yield s
    if s.process.poll() is None:
        s.stop()


@pytest.fixture(scope="module")
def paper():
    p = fs.run_qft("analyze", "--json")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def paper_design():
    """The paper's design file, as `qft` writes it (the Python package reads it with the same reader)."""
    return h.Design.paper().data


def test_analyze_equals_qft_analyze_json(server, paper):
    status, answer = server.request("/api/analyze", paper_design())
    assert status == 200, answer
    assert answer.keys() == paper.keys()
    for key in paper:
        assert answer[key] == paper[key], key


def test_session_gives_the_design_the_server_started_with_and_the_chart(server):
    status, s = server.request("/api/session")
    assert status == 200
    assert s["design"] == paper_design()
    assert [t["w"] for t in s["chart"]["templates"]] == s["design"]["specs"]["frequencies"]
    assert all(t["bound"] and len(t["hull"]) >= 3 for t in s["chart"]["templates"]) and s["chart"]["u_contour"]
    assert s["plant"]["ke"] == {"nominal": 75000.0, "min": 50000.0, "max": 100000.0, "unit": "N/m"}
    assert s["structures"][0] == "auto" and "pdd2" in s["structures"]


def test_design_equals_qft_design_and_its_prefilter_is_the_engines(server, tmp_path):
    p = fs.run_qft("design", "--json", "--out", tmp_path / "design.json")
    assert p.returncode == 0, p.stderr
    written, summary = json.loads((tmp_path / "design.json").read_text()), json.loads(p.stdout)
    status, answer = server.request("/api/design", {})
    assert status == 200, answer
    assert answer["design"] == written
    assert answer["outcome"]["structure"] == summary["structure"] and answer["outcome"]["cost"] == summary["cost"]
    # The prefilter step alone, for the engine's own K, is the engine's F bit for bit.
    status, fit = server.request("/api/prefilter", written)
    assert status == 200, fit
    assert fit["prefilter"] == written["prefilter"]


def test_response_step_equals_qft_step_json(server):
    status, r = server.request("/api/response", paper_design())
    assert status == 200, r
    p = fs.run_qft("step", "--json")
    theirs = json.loads(p.stdout)
    assert r["t"] == theirs["t"] and r["force"] == theirs["F"]
    assert len(r["w"]) == len(r["t_db"]) == len(r["ft_db"]) == len(r["bu_db"]) == len(r["bl_db"])


def bad_designs():
    d = paper_design()
    improper = json.loads(json.dumps(d))
    improper["controller"]["num"] = [1.0, 0.0, 0.0, 0.0, 0.0]
    unknown = {**d, "gain": 1.0}
    huge = json.dumps(d).replace("0.004", "1e999", 1)
    return [
        (b"{not json", "not valid JSON"),
        (json.dumps(unknown).encode(), "unknown field `gain`"),
        (huge.encode(), "controller.num"),
        (json.dumps(improper).encode(), "improper"),
        (json.dumps({k: v for k, v in d.items() if k != "prefilter"}).encode(), "prefilter"),
    ]


@pytest.mark.parametrize("route", ["/api/loop", "/api/analyze", "/api/response", "/api/prefilter",
                                   "/api/export?folder=x"])
def test_bad_designs_are_400_naming_the_field(server, route):
    for raw, named in bad_designs():
        status, answer = server.request(route, raw=raw)
        assert status == 400 and named in answer["error"], (route, raw[:80], answer)
    assert not (server.out / "x").exists()


def test_bad_design_options_and_oversized_bodies(server):
    for body, named in [({"budget": -1}, "budget"), ({"seed": -3}, "seed"), ({"structure": "pid"}, "structure"),
                        ({"speed": 1}, "unknown field `speed`")]:
        status, answer = server.request("/api/design", body)
        assert status == 400 and named in answer["error"], (body, answer)
    status, answer = server.request("/api/design", raw=b'{"budget": 1e999}')
    assert status == 400 and answer["error"].startswith("budget: "), answer
    status, _ = server.request("/api/analyze", raw=b" " * (64 * 1024 + 1))
    assert status == 413


def test_exports_stay_under_out(server, tmp_path):
    for folder in ["../escape", "/tmp/abs", "..", "a/b", "%2e%2e", ""]:
        status, answer = server.request(f"/api/export?folder={folder}", paper_design())
        assert status == 400 and "folder" in answer["error"], (folder, answer)
    status, answer = server.request("/api/export", paper_design())
    assert status == 400 and "folder" in answer["error"], answer
    assert not (server.out.parent / "escape").exists() and not (fs.REPO / "escape").exists()
    status, answer = server.request("/api/export?folder=ok", paper_design())
    assert status == 200, answer
    assert all(p.startswith(str(server.out / "ok")) for p in answer["paths"]), answer["paths"]


def mutate(text, rng):
    """`text` with a few random edits: characters replaced, deleted, duplicated or a number replaced."""
    chars = list(text)
    for _ in range(rng.randint(1, 4)):
        i = rng.randrange(len(chars))
        op = rng.randrange(4)
        if op == 0:
            chars[i] = rng.choice('{}[]":,0123456789.eE-+nulltrue ')
        elif op == 1:
            del chars[i]
        elif op == 2:
            chars.insert(i, chars[i])
        else:
            chars[i:i + 1] = list(rng.choice(["1e999", "-0", "NaN", "null", "[]", "{}", '"x"', "1e-320", "-1"]))
    return "".join(chars).encode()


def test_fuzzed_bodies_never_bring_the_server_down(server):
    rng = random.Random(16)
    text = json.dumps(paper_design())
    seen = set()
    for _ in range(300):
        route = rng.choice(["/api/loop", "/api/analyze", "/api/response", "/api/design"])
        raw = mutate(text if route != "/api/design" else '{"structure": "pdd2", "seed": 1, "budget": 5000}', rng)
        status, answer = server.request(route, raw=raw)
        assert status in (200, 400, 413, 422), (route, raw[:120], status, answer)
        if status != 200:
            assert isinstance(answer, dict) and answer["error"], (route, raw[:120], answer)
        seen.add(status)
    assert server.process.poll() is None, "the server died"
    assert 400 in seen and 200 in seen, seen


def test_ctrl_c_stops_the_server_cleanly(tmp_path):
    s = Server(tmp_path / "out")
    assert s.request("/api/session")[0] == 200
    assert s.stop() == 0
    assert "stopped" in s.process.stdout.read()


def browser():
    webdriver = fs.require("selenium.webdriver")
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = screenshots.chromium()
    for flag in ["--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1400,1100"]:
        options.add_argument(flag)
    driver = shutil.which("chromedriver")
    if driver is None:
        pytest.fail("chromedriver is not installed: apt-get install chromium-driver (scripts/test does)")
    return webdriver.Chrome(service=Service(driver), options=options)


def wait(condition, seconds, what):
    end = time.time() + seconds
    while time.time() < end:
        if condition():
            return
        time.sleep(0.1)
    pytest.fail(f"waited {seconds} s for {what}")


def test_the_page_shapes_designs_and_exports(server):
    image = fs.require("PIL.Image")
    validation = fs.require("fmpy.validation")
    d = browser()
    try:
        d.get(server.url + "/")
        state = lambda: d.execute_script("return document.body.dataset.state")  # noqa: E731
        wait(lambda: state() == "ready", 120, "the first analysis")
        # Read in one script each: the page redraws these elements on every update.
        table = lambda: d.execute_script(  # noqa: E731
            "return [...document.querySelectorAll('#spec-table tbody tr')].map(r => r.innerText.replace(/\\s+/g, ' ').trim())")
        loop = lambda: d.execute_script("const l = document.getElementById('loop'); return l && l.getAttribute('d')")  # noqa: E731
        assert len(d.find_elements("css selector", "#nichols .template")) == 10
        assert len(d.find_elements("css selector", "#nichols .bound circle")) > 100
        before_table, before_loop = table(), loop()
        assert any("NOT MET" in row for row in before_table), before_table  # the paper's K misses M
        # Halve the gain (6 dB down): the loop moves and the analysis changes.
        gain = d.find_element("css selector", '#elements [data-element="0"] input[name="k"]')
        k = float(gain.get_attribute("value"))
        keys = fs.require("selenium.webdriver.common.keys").Keys
        gain.send_keys(keys.CONTROL, "a")
        gain.send_keys(str(k / 2), keys.ENTER)
        wait(lambda: loop() != before_loop and state() == "ready" and table() != before_table, 60, "the update")
        # Undo brings the paper's K back (its chart and its table), redo the halved gain again.
        gain_now = lambda: float(d.execute_script(  # noqa: E731
            "return document.querySelector('#elements [data-element=\"0\"] input[name=\"k\"]').value"))
        halved_table = table()
        d.find_element("id", "undo").click()
        wait(lambda: state() == "ready" and loop() == before_loop and table() == before_table, 60, "the undo")
        assert gain_now() == k
        d.find_element("id", "redo").click()
        wait(lambda: state() == "ready" and table() == halved_table, 60, "the redo")
        assert gain_now() == float(f"{k / 2:.6g}")
        d.find_element("id", "auto").click()
        wait(lambda: "designed" in d.find_element("id", "status").text, 300, "the automatic design")
        wait(lambda: state() == "ready" and d.execute_script("return document.body.dataset.met") == "true", 60,
             "the analysis of the design")
        assert all(row.endswith("met") and "NOT MET" not in row for row in table()), table()
        d.find_element("id", "folder").clear()
        d.find_element("id", "folder").send_keys("page")
        d.find_element("id", "export").click()
        wait(lambda: d.execute_script("return document.body.dataset.exported"), 300, "the export")
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        shot = ARTIFACTS / "serve.png"
        d.save_screenshot(str(shot))
    finally:
        d.quit()
    share, colours = screenshots.drawn(image.open(shot).convert("RGB"))
    assert share > 0.1 and colours > 20, (share, colours)
    for name in fs.ALL_FMU_NAMES:
        assert validation.validate_fmu(str(server.out / "page" / f"{name}.fmu")) == [], name
