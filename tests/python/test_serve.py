"""`qft serve` as a user meets it: the server started on a free port, its JSON API against the
command line (the same analysis, design, prefilter and step, key for key), the requests it
refuses (400 naming the field, 413 above the body limit, exports outside --out), a fuzz of the
request bodies that must never bring it down, Ctrl-C, and the page driven in headless Chromium
(selenium with Debian's chromium-driver): drawn, edited, designed automatically and exported,
the exported FMUs validated by fmpy. The page's screenshot is kept as
target/test-artifacts/serve.png.

And as an attacker's page and a careless client meet it (issue 23): another Host, no token, a
cross-origin "simple" POST, a symlink in --out, an existing export folder, a controller of order
1000, abandoned slow requests, sockets that never finish, Ctrl-C mid-analysis, memory over 200
mixed requests, extreme numbers in every numeric field of the design, and the same design
asked for by four clients at once.
"""

import contextlib
import json
import random
import re
import shutil
import signal
import socket
import subprocess
import threading
import time
import urllib.error
import urllib.request

import pytest

import fmu_support as fs
from design_fuzz import EXTREMES, numeric_paths, weighted_design, with_value
import screenshots

import hydraulic_qft as h

ARTIFACTS = fs.REPO / "target" / "test-artifacts"


class Server:
    """`qft serve --port 0 --out OUT`, its address and token read from what it prints."""

    def __init__(self, out, *flags):
        self.out = out
        self.process = subprocess.Popen([str(fs.qft_path()), "serve", "--port", "0", "--out", str(out), *flags],
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.process.stdout.readline()
        match = re.search(r"http://(127\.0\.0\.1:(\d+))/\?token=([0-9a-f]+) ", line)
        assert match, f"qft serve printed {line!r}; stderr: {self.process.stderr.read() if not line else ''}"
        self.hostport, self.port, self.token = match[1], int(match[2]), match[3]
        self.url = f"http://{self.hostport}"
        self.page = f"{self.url}/?token={self.token}"

    def request(self, path, body=None, raw=None, headers=None, token=True, timeout=300):
        """(status, answer JSON or text) of GET `path`, or POST of `body` (JSON) or `raw` bytes, with
        the token and a JSON content type unless `token` is false or `headers` replaces them."""
        data = raw if raw is not None else (None if body is None else json.dumps(body).encode())
        sent = {"X-Qft-Token": self.token} if token else {}
        if data is not None:
            sent["Content-Type"] = "application/json"
        sent.update(headers or {})
        req = urllib.request.Request(self.url + path, data=data, method="GET" if data is None else "POST",
                                     headers=sent)
        try:
            with urllib.request.urlopen(req, timeout=timeout) as r:
                status, text = r.status, r.read().decode()
        except urllib.error.HTTPError as e:
            status, text = e.code, e.read().decode()
        try:
            return status, json.loads(text)
        except json.JSONDecodeError:
            return status, text

    def raw_post(self, path, body):
        """A socket that has sent a whole POST of `body` (JSON) with the token, not yet read."""
        data = json.dumps(body).encode()
        s = socket.create_connection(("127.0.0.1", self.port))
        head = (f"POST {path} HTTP/1.1\r\nHost: {self.hostport}\r\nX-Qft-Token: {self.token}\r\n"
                f"Content-Type: application/json\r\nContent-Length: {len(data)}\r\n\r\n")
        s.sendall(head.encode() + data)
        return s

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
    status, answer = server.request("/api/analyze", raw=b" " * (64 * 1024 + 1))
    assert status == 413 and "larger than 65536 bytes" in answer["error"], answer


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


def test_only_requests_naming_the_server_with_its_token_are_served(server):
    for path in ["/", "/page.js", "/api/session"]:
        status, answer = server.request(path, headers={"Host": "evil.example"})
        assert status == 403 and "Host `evil.example` is not this server" in answer["error"], (path, answer)
        status, _ = server.request(path, headers={"Host": f"evil.example:{server.port}"})
        assert status == 403, path
    assert server.request("/api/session", headers={"Host": f"localhost:{server.port}"})[0] == 200
    for token in [None, "0" * len(server.token), server.token[:-1]]:
        headers = {} if token is None else {"X-Qft-Token": token}
        status, answer = server.request("/api/session", headers=headers, token=False)
        assert status == 403 and "?token=" in answer["error"], answer
        status, _ = server.request("/api/export?folder=tokenless", paper_design(), headers=headers, token=False)
        assert status == 403
    assert not (server.out / "tokenless").exists()
    # The page itself is served without the token (it holds no data); its API calls need it.
    assert server.request("/", token=False)[0] == 200
    assert server.request(f"/api/session?token={server.token}", token=False)[0] == 200


def test_a_cross_origin_simple_post_writes_nothing(server):
    """What a browser sends for another site's `fetch` without a preflight: text/plain, its Origin."""
    body = json.dumps(paper_design()).encode()
    status, answer = server.request("/api/export?folder=attack", raw=body, headers={"Content-Type": "text/plain"})
    assert status == 415 and "application/json" in answer["error"], answer
    status, answer = server.request("/api/export?folder=attack", raw=body,
                                    headers={"Origin": "http://evil.example"})
    assert status == 403 and "Origin" in answer["error"], answer
    for route in ["/api/analyze", "/api/design"]:
        status, _ = server.request(route, raw=body, headers={"Content-Type": "text/plain;charset=UTF-8"})
        assert status == 415, route
    assert not (server.out / "attack").exists()
    # The server's own origin is its page's.
    status, _ = server.request("/api/loop", paper_design(), headers={"Origin": server.url})
    assert status == 200


def test_every_answer_carries_the_security_headers(server):
    req = urllib.request.Request(server.url + "/")
    with urllib.request.urlopen(req, timeout=30) as r:
        headers = r.headers
    csp = headers["Content-Security-Policy"]
    assert "default-src 'none'" in csp and "script-src 'self'" in csp and "frame-ancestors 'none'" in csp, csp
    assert headers["X-Frame-Options"] == "DENY" and headers["X-Content-Type-Options"] == "nosniff"
    assert headers["Referrer-Policy"] == "no-referrer"


def test_exports_never_follow_a_symlink_and_replace_only_when_asked(server, tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (server.out).mkdir(parents=True, exist_ok=True)
    (server.out / "link").symlink_to(elsewhere, target_is_directory=True)
    for overwrite in ["", "&overwrite=true"]:
        status, answer = server.request(f"/api/export?folder=link{overwrite}", paper_design())
        assert status == 400 and "symbolic link" in answer["error"], answer
    assert list(elsewhere.iterdir()) == []
    assert (server.out / "link").is_symlink()
    status, first = server.request("/api/export?folder=twice", paper_design())
    assert status == 200, first
    (server.out / "twice" / "stale.txt").write_text("from an earlier export")
    status, answer = server.request("/api/export?folder=twice", paper_design())
    assert status == 409 and answer["exists"] is True and "overwrite=true" in answer["error"], answer
    assert (server.out / "twice" / "stale.txt").exists()
    status, second = server.request("/api/export?folder=twice&overwrite=true", paper_design())
    assert status == 200 and sorted(second["paths"]) == sorted(first["paths"]), second
    # Replaced whole, and no staging folder left behind.
    assert not (server.out / "twice" / "stale.txt").exists()
    assert not [p for p in server.out.iterdir() if p.name.startswith(".qft-")]


def order(n):
    """The paper's design with a stable controller of order `n` (n real poles and zeros)."""
    d = paper_design()
    num, den = [2e-3], [1.0]
    for i in range(n):
        z = 10 ** (0.15 * i)
        num = [a + b for a, b in zip(num + [0.0], [0.0] + [x / z for x in num])]
        den = [a + b for a, b in zip(den + [0.0], [0.0] + [x / (1.5 * z) for x in den])]
    # Descending powers: the products above were built ascending.
    d["controller"] = {"num": num[::-1], "den": den[::-1]}
    return d


def test_a_controller_of_order_1000_is_refused_at_once(server):
    for route in ["/api/loop", "/api/analyze", "/api/response", "/api/prefilter", "/api/export?folder=big"]:
        d = paper_design()
        d["controller"]["den"] = [1.0] + [0.0] * 999 + [1.0]
        t = time.perf_counter()
        status, answer = server.request(route, d)
        elapsed = time.perf_counter() - t
        assert status == 400 and "controller.den" in answer["error"] and "order 12" in answer["error"], answer
        fs.report(f"order 1000 refused by {route}, s", f"{elapsed:.4f}")
        assert elapsed < 0.1, (route, elapsed)
    assert not (server.out / "big").exists()


def tight_server(folder):
    """A server whose specs ask |T| <= 1.05: a design request there spends the whole default
    budget (900000 shapes, about 30 s on 2 cores) before it says no design is found, the
    longest work a request within the reader's bounds can ask for (an order-12 analysis takes
    0.2 s)."""
    d = paper_design()
    d["specs"]["m"] = 1.05
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "tight.json").write_text(json.dumps(d))
    return Server(folder / "out", "--design", str(folder / "tight.json"))


@pytest.fixture(scope="module")
def slow_server(tmp_path_factory):
    s = tight_server(tmp_path_factory.mktemp("slow"))
    yield s
    if s.process.poll() is None:
        s.stop()


def test_abandoned_slow_requests_free_the_queue(slow_server):
    server = slow_server
    alone = min(timed(lambda: server.request("/api/analyze", paper_design())) for _ in range(3))
    # One leaves while the engine computes its templates and bounds, one during its search.
    for delay in (0.3, 1.2):
        s = server.raw_post("/api/design", {})
        time.sleep(delay)
        s.close()
    after = timed(lambda: server.request("/api/analyze", paper_design()))
    fs.report("analysis after two abandoned 30 s design requests, s (alone)", f"{after:.3f} ({alone:.3f})")
    assert after < 2 * alone, (after, alone)


def timed(call):
    t = time.perf_counter()
    status, answer = call()
    assert status == 200, answer
    return time.perf_counter() - t


def test_sockets_that_never_finish_are_closed_while_requests_are_served(server):
    held = []
    for i in range(50):
        s = socket.create_connection(("127.0.0.1", server.port))
        # Half the headers, or the headers and half the body.
        s.sendall(b"GET / HTTP/1.1\r\nHost: x" if i % 2 else
                  f"POST /api/loop HTTP/1.1\r\nHost: {server.hostport}\r\nContent-Length: 100\r\n\r\n{{".encode())
        held.append(s)
    start = time.perf_counter()
    assert server.request("/api/analyze", paper_design())[0] == 200
    for s in held:
        s.settimeout(30)
        while s.recv(4096):
            pass  # the 408 of a body that never came, then the close
        s.close()
    fs.report("50 held sockets all closed after, s", f"{time.perf_counter() - start:.2f}")
    assert time.perf_counter() - start < 30


def test_ctrl_c_during_a_computation_exits_within_2_s(tmp_path):
    s = tight_server(tmp_path)  # a design there spends its whole budget: about 30 s
    def ask():
        with contextlib.suppress(OSError):  # the server goes away mid-request: that is the point
            s.request("/api/design", {}, timeout=120)

    client = threading.Thread(target=ask, daemon=True)
    client.start()
    time.sleep(1.5)
    assert client.is_alive(), "the design answered before SIGINT: nothing was running"
    start = time.perf_counter()
    assert s.stop() == 0
    fs.report("SIGINT during a design to exit, s", f"{time.perf_counter() - start:.2f}")
    assert time.perf_counter() - start < 2.0
    assert "stopped" in s.process.stdout.read()


def test_memory_stays_bounded_over_200_mixed_requests(tmp_path):
    psutil = fs.require("psutil")
    s = Server(tmp_path / "out")
    rng = random.Random(23)
    try:
        for i in range(200):
            route = rng.choice(["/api/loop", "/api/analyze", "/api/response", "/api/prefilter", "/api/session"])
            d = order(rng.choice([2, 6, 12])) if rng.random() < 0.3 else paper_design()
            status, answer = s.request(route, None if route == "/api/session" else d)
            assert status in (200, 422), (route, answer)
        status, _ = s.request("/api/design", {"structure": "pdd2", "budget": 20000})
        assert status in (200, 422)
        status, _ = s.request("/api/export?folder=m", paper_design())
        assert status == 200
        peak = psutil.Process(s.process.pid).memory_info().rss
        with open(f"/proc/{s.process.pid}/status") as f:
            hwm = next(int(line.split()[1]) * 1024 for line in f if line.startswith("VmHWM"))
        fs.report("RSS after 200 mixed requests, peak (VmHWM), MB", f"{peak / 1e6:.0f} ({hwm / 1e6:.0f})")
        assert max(peak, hwm) < 300e6, (peak, hwm)
    finally:
        s.stop()


def test_the_same_design_request_gives_the_same_answer_under_load(server):
    ask = {"structure": "pdd2", "seed": 1, "budget": 20000}
    alone = server.request("/api/design", ask)
    answers = [None] * 4

    def client(i):
        answers[i] = server.request("/api/design", ask)

    threads = [threading.Thread(target=client, args=(i,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for status, answer in answers:
        assert status == alone[0]
        strip = lambda a: {k: v for k, v in a.items() if k != "outcome"} if status == 200 else a["outcome"]["kind"]  # noqa: E731
        assert strip(answer) == strip(alone[1])


def test_extreme_numbers_in_every_field_are_classified_by_every_route(server):
    rng = random.Random(2323)
    base = weighted_design()
    routes = ["/api/loop", "/api/analyze", "/api/response", "/api/prefilter"]
    seen = set()
    for path in numeric_paths(base):
        for value in rng.sample(EXTREMES, 3):
            route = rng.choice(routes)
            status, answer = server.request(route, with_value(base, path, value), timeout=120)
            assert status in (200, 400, 422), (route, path, value, status, answer)
            assert status == 200 or answer["error"], (route, path, value, answer)
            seen.add(status)
    assert server.process.poll() is None
    assert {200, 400} <= seen, seen


def browser():
    webdriver = fs.require("selenium.webdriver")
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    options.binary_location = screenshots.chromium()
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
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
        d.get(server.page)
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
        # Under its Content-Security-Policy the page loaded and ran everything it needs.
        blocked = [e["message"] for e in d.get_log("browser") if "Content Security Policy" in e["message"]]
        assert blocked == [], blocked
    finally:
        d.quit()
    share, colours = screenshots.drawn(image.open(shot).convert("RGB"))
    assert share > 0.1 and colours > 20, (share, colours)
    for name in fs.ALL_FMU_NAMES:
        assert validation.validate_fmu(str(server.out / "page" / f"{name}.fmu")) == [], name
