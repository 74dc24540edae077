"""``ompl-field serve``: the route service's API against the library and ``plan``, its
refusals, its behaviour under load and with slow requests (held by a hook, not timed),
and its web page in Debian's Chromium (Selenium with Debian's chromedriver)."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import urllib.error
import urllib.request
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

import ompl_field as of
from conftest import run_cli

pytest.importorskip("starlette", reason="the serve extra is not installed (pip install -e '.[serve]')")
uvicorn = pytest.importorskip("uvicorn", reason="the serve extra is not installed (pip install -e '.[serve]')")

from ompl_field.export import to_lonlat  # noqa: E402
from ompl_field.serve import RouteService  # noqa: E402
from ompl_field.serve.app import create_app  # noqa: E402

#: EnergyAStar refined until it converges (the default's 0.25 s may stop it part way on a
#: busy machine, measured 3e-6 apart in energy): the comparisons at 1e-9 then hold
#: whatever the load
EXACT = "EnergyAStar[refine=30]"

CHROMIUM = shutil.which("chromium") or ("/usr/bin/chromium" if Path("/usr/bin/chromium").exists() else None)
CHROMEDRIVER = shutil.which("chromedriver") or ("/usr/bin/chromedriver" if Path("/usr/bin/chromedriver").exists()
                                                else None)


class Gate:
    """The service's ``before_solve`` hook: a request whose vehicle is ``large`` waits in
    it until :meth:`open` (or fails, with ``vehicle=fire-sprinkler``), so that slow and
    failing requests are made without depending on how fast anything runs."""

    def __init__(self) -> None:
        self.opened = threading.Event()
        self.entered = threading.Semaphore(0)

    def __call__(self, endpoint, query):
        if query.get("vehicle") == "fire-sprinkler":
            raise RuntimeError("a fault injected by the test")
        if query.get("vehicle") == "large":
            self.entered.release()
            self.opened.wait(120)

    def open(self):
        self.opened.set()


@pytest.fixture(scope="module")
def field():
    return of.datasets.demo_field(90.0)


@contextlib.contextmanager
def serving(service, workers, queue):
    """The app over ``service`` on 127.0.0.1 (any free port), in a thread; yields its URL."""
    app = create_app(service, workers=workers, queue=queue)
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning", access_log=False))
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    t = threading.Thread(target=srv.run, kwargs={"sockets": [sock]}, daemon=True)
    t.start()
    for _ in range(2400):
        if srv.started:
            break
        threading.Event().wait(0.05)
    assert srv.started
    try:
        yield f"http://127.0.0.1:{sock.getsockname()[1]}"
    finally:
        srv.should_exit = True
        t.join(60)


@pytest.fixture(scope="module")
def server(field):
    """The app with 2 workers and a queue of 16."""
    gate = Gate()
    service = RouteService(field, time_limit=120.0, before_solve=gate)
    with serving(service, 2, 16) as base:
        yield base, gate, service
        gate.open()


def get(base, path, method="GET", data=None):
    """(status, decoded JSON or bytes) of one request."""
    req = urllib.request.Request(base + path, method=method, data=data)
    try:
        with urllib.request.urlopen(req, timeout=300) as r:
            status, body, kind = r.status, r.read(), r.headers.get("Content-Type", "")
    except urllib.error.HTTPError as e:
        status, body, kind = e.code, e.read(), e.headers.get("Content-Type", "")
    return status, json.loads(body) if "json" in kind else body


def ll(field, xy):
    lon, lat = to_lonlat(field, [xy[0]], [xy[1]])
    return f"{float(lon[0])!r},{float(lat[0])!r}"


def cell_ll(field, r, c):
    return ll(field, field.cell_to_world(r, c))


@pytest.fixture(scope="module")
def pts(field):
    p = of.datasets.demo_points(field)
    return {k: ll(field, v) for k, v in p.items()}


def test_route_is_plan_s_route(server, field, pts):
    """The same query through the API and ``ompl-field plan --json``: the same route and
    figures, energy to 1e-9."""
    base, _, _ = server
    status, f = get(base, f"/route?start={pts['G']}&goal={pts['F']}&vehicle=medium&planner={EXACT}")
    assert status == 200, f
    assert f["type"] == "Feature" and f["geometry"]["type"] == "LineString"
    p = run_cli("plan", "--demo", "--start", pts["G"], "--goal", pts["F"], "--crs", "EPSG:4326", "--json",
                "--planner", EXACT)
    assert p.returncode == 0, p.stderr
    plan = json.loads(p.stdout)
    props = f["properties"]
    for k in ("energy_j", "length_m", "elevation_gain_m", "elevation_loss_m", "surface_length_m"):
        assert props[k] == pytest.approx(plan[k], rel=1e-9), k
    assert props["n_vertices"] == plan["n_vertices"] == len(f["geometry"]["coordinates"])
    assert props["planner"] == plan["planner"] and props["vehicle"] == "medium"
    # the geometry is the route's vertices in lon/lat: its ends are the start and goal cells' centres
    (x0, y0), (x1, y1) = plan["start"], plan["goal"]
    lon, lat = to_lonlat(field, [x0, x1], [y0, y1])
    coords = np.array(f["geometry"]["coordinates"])
    assert np.allclose(coords[[0, -1], :2], np.column_stack([lon, lat]), atol=1e-6)
    prof = props["profile"]
    assert prof["distance_m"][0] == 0 and prof["distance_m"][-1] == pytest.approx(props["length_m"], rel=1e-6)


def test_via_points_make_legs_that_add_up(server, pts):
    base, _, _ = server
    status, f = get(base, f"/route?start={pts['G']}&goal={pts['F']}&via={pts['I']}&planner={EXACT}")
    assert status == 200, f
    legs = f["properties"]["legs"]
    assert [(leg["from"], leg["to"]) for leg in legs] == [("start", "via[0]"), ("via[0]", "goal")]
    # each leg is the route between its ends; the whole route's energy their sum
    for leg, (a, b) in zip(legs, ((pts["G"], pts["I"]), (pts["I"], pts["F"]))):
        s, one = get(base, f"/route?start={a}&goal={b}&planner={EXACT}")
        assert s == 200 and one["properties"]["energy_j"] == pytest.approx(leg["energy_j"], rel=1e-9)
    assert f["properties"]["energy_j"] == pytest.approx(sum(leg["energy_j"] for leg in legs), rel=1e-9)


def test_matrix_and_tour_are_the_library_s(server, field):
    base, _, _ = server
    p = of.datasets.demo_points(field)
    names = ["G", "F", "I"]
    q = ";".join(ll(field, p[n]) for n in names)
    status, m = get(base, f"/matrix?points={q}&vehicle=medium")
    assert status == 200, m
    M = of.leg_matrix(field, "medium", {f"P{i}": p[n] for i, n in enumerate(names)})
    assert np.allclose(np.array(m["energy_j"], dtype=float), M.costs, rtol=1e-9)
    targets = {f"P{i}": p[n] for i, n in enumerate(names)}
    # the lattice legs repeat exactly; refined legs (0.25 s each) as far as a bounded refinement does
    status, t = get(base, f"/tour?points={q}&vehicle=medium&refine=false")
    assert status == 200, t
    tour = of.plan_tour(field, "medium", targets, start="P0", refine=False)
    assert t["properties"]["order"] == tour.stops
    assert t["properties"]["energy_j"] == pytest.approx(tour.energy_j, rel=1e-9)
    assert len(t["features"]) == len(tour.legs)
    status, t = get(base, f"/tour?points={q}&vehicle=medium")
    assert status == 200 and t["properties"]["order"] == tour.stops, t  # the order is chosen on the lattice legs
    assert t["properties"]["energy_j"] <= tour.energy_j * (1 + 1e-6)   # refined legs are never dearer


@pytest.mark.parametrize("to", [False, True])
def test_reach_is_the_library_s_isochrones(server, field, to):
    """/reach's polygons are cost_surface's isochrones at the same budgets (the same cells
    counted under each), from one source and towards two."""
    base, _, _ = server
    p = of.datasets.demo_points(field)
    names = ["G", "F"] if to else ["G"]
    full = of.cost_surface(field, "medium", [p[n] for n in names], to=to)
    top = float(np.max(full.energy[np.isfinite(full.energy)]))
    levels = [top / 8, top / 4]
    q = ";".join(ll(field, p[n]) for n in names)
    status, fc = get(base, f"/reach?source={q}&budgets={levels[1]!r},{levels[0]!r}&to={str(to).lower()}")
    assert status == 200, fc
    assert fc["type"] == "FeatureCollection" and fc["properties"]["budgets_j"] == levels
    ref = of.cost_surface(field, "medium", [p[n] for n in names], to=to, budget=levels[1]).isochrones(levels)
    assert [f["properties"]["cells"] for f in fc["features"]] == [f["properties"]["cells"] for f in ref["features"]]
    for lev, f in zip(levels, fc["features"]):  # the cells under each level of the whole surface
        assert f["properties"]["cells"] == int((full.energy <= lev).sum()) > 0
        assert f["geometry"]["type"] == "MultiPolygon" and f["geometry"]["coordinates"]
    assert fc["features"][0]["properties"]["cells"] < fc["features"][1]["properties"]["cells"]


@pytest.fixture(scope="module")
def water(field):
    """A water cell of the demo (impassable), as LON,LAT."""
    r, c = np.argwhere(~field.passable)[len(np.argwhere(~field.passable)) // 2]
    return cell_ll(field, r, c)


@pytest.mark.parametrize("path,status,parameter,kind,words", [
    ("/route?goal={G}", 400, "start", "bad_parameter", "start is required"),
    ("/route?start={G}&goal=1;2", 400, "goal", "bad_parameter", "LON,LAT"),
    ("/route?start={G}&goal=x,36.5", 400, "goal", "bad_parameter", "'x' is not a number"),
    ("/route?start={G}&goal=-84.2,136.5", 400, "goal", "bad_parameter", "not in [-90, 90]"),
    ("/route?start={G}&goal=-84.2,nan", 400, "goal", "bad_parameter", "finite"),
    ("/route?start={G}&goal=-80.0,36.5", 422, "goal", "out_of_bounds", "outside the raster"),
    ("/route?start={G}&goal=36.5,-84.2", 422, "goal", "out_of_bounds", "swapped"),   # lat,lon given
    ("/route?start={W}&goal={G}", 422, "start", "impassable", "impassable"),            # on water
    ("/route?start={G}&goal={G}", 422, "goal", "same_point", "same point"),
    ("/route?start={G}&goal={F}&vehicle=tank", 400, "vehicle", "unknown_vehicle", "medium"),
    ("/route?start={G}&goal={F}&vehicle=/etc/passwd", 400, "vehicle", "unknown_vehicle", "unknown vehicle"),
    ("/route?start={G}&goal={F}&planner=RRTstar", 400, "planner", "bad_parameter", "EnergyAStar"),
    ("/route?start={G}&goal={F}&planner=EnergyAStar[moves=5]", 400, "planner", "bad_parameter", "moves"),
    ("/route?start={G}&goal={F}&timeout=0", 400, "timeout", "bad_parameter", "(0, 120]"),
    ("/route?start={G}&goal={F}&start={F}", 400, "start", "bad_parameter", "twice"),
    ("/route?start={G}&goal={F}&file=x", 400, "file", "bad_parameter", "unknown parameter"),
    ("/route?start={G}&goal={F}&via=" + ";".join(["{I}"] * 9), 400, "via", "bad_parameter", "at most 8"),
    ("/matrix?points={G}", 400, "points", "bad_parameter", "at least 2"),
    ("/tour?points={G};{W}", 422, "points[1]", "impassable", "impassable"),
    ("/tour?points={G};{F}&closed=maybe", 400, "closed", "bad_parameter", "true or false"),
    ("/reach?budgets=1e6", 400, "source", "bad_parameter", "source is required"),
    ("/reach?source={G}", 400, "budgets", "bad_parameter", "budgets is required"),
    ("/reach?source={G}&budgets=1e6,-2", 400, "budgets", "bad_parameter", "positive"),
    ("/reach?source={G}&budgets=" + ",".join(["1"] * 9), 400, "budgets", "bad_parameter", "at most 8"),
    ("/reach?source={W}&budgets=1e6", 422, "source[0]", "impassable", "impassable"),
    ("/reach?source={G}&budgets=1e6&budget=1", 400, "budget", "bad_parameter", "unknown parameter"),
    ("/route/../../etc/passwd", 404, None, "not_found", "no such endpoint"),
    ("/route?start={G}&goal={F}&x=" + "9" * 5000, 414, None, "too_large", "at most 4096"),
])
def test_bad_requests_are_json_naming_the_parameter(server, pts, water, path, status, parameter, kind, words):
    base, _, _ = server
    got, body = get(base, path.format(W=water, **pts))
    assert got == status, body
    e = body["error"]
    assert (e["status"], e["parameter"], e["kind"]) == (status, parameter, kind), e
    assert words in e["message"], e["message"]


def test_bodies_other_methods_and_faults_are_refused_and_the_server_lives(server, pts):
    base, _, _ = server
    s, body = get(base, "/route", method="POST", data=b"x" * 100)
    assert s == 413 and body["error"]["kind"] == "too_large"
    s, body = get(base, "/route", method="DELETE")
    assert s == 405 and "GET only" in body["error"]["message"]
    s, body = get(base, f"/route?start={pts['G']}&goal={pts['F']}&vehicle=fire-sprinkler")
    assert s == 500 and "a fault injected by the test" in body["error"]["message"]
    assert get(base, "/health")[0] == 200


def test_no_route_is_422():
    """An island in a lake: a route off it has no way (a field of its own, no HTTP)."""
    z = np.zeros((12, 12))
    lc = np.full((12, 12), 6)      # water
    lc[1:4, 1:4] = 2               # the island, soil
    lc[7:11, 7:11] = 2             # the mainland
    f = of.FieldModel.from_arrays(z, lc, 30.0, crs="EPSG:32616")
    svc = RouteService(f)
    island, mainland = (cell_ll(f, r, c) for r, c in ((2, 2), (9, 9)))
    from ompl_field.serve import RequestError

    with pytest.raises(RequestError) as err:
        svc.route({"start": island, "goal": mainland})
    assert (err.value.status, err.value.kind, err.value.parameter) == (422, "no_route", None)
    assert "no route for vehicle medium" in err.value.message


def test_a_held_request_times_out_without_blocking_others_and_a_full_queue_is_503(server, pts):
    """Requests held in the hook: one past its own limit is 504 while another is
    answered; with both workers held and the queue full the next is 503 at once."""
    _, gate, service = server
    with serving(service, 2, 1) as base:
        held = f"/route?start={pts['G']}&goal={pts['F']}&vehicle=large"
        with ThreadPoolExecutor(4) as pool:
            late = pool.submit(get, base, held + "&timeout=0.5")
            assert gate.entered.acquire(timeout=120)          # it is in the hook, on a worker
            s, f = get(base, f"/route?start={pts['G']}&goal={pts['I']}")  # the other worker answers
            assert s == 200 and f["properties"]["energy_j"] > 0
            s, body = late.result(timeout=120)
            assert s == 504 and body["error"]["kind"] == "timeout", body
            # the first is still held in its worker; a second fills the other, a third the queue
            second = pool.submit(get, base, held)
            assert gate.entered.acquire(timeout=120)
            queued = pool.submit(get, base, held)
            for _ in range(2400):
                if get(base, "/health")[1]["running_or_waiting"]["route"] == 3:
                    break
                threading.Event().wait(0.05)
            s, body = get(base, f"/route?start={pts['G']}&goal={pts['I']}")
            assert s == 503 and body["error"]["kind"] == "busy", body
            gate.open()
            assert second.result(timeout=300)[0] == 200 and queued.result(timeout=300)[0] == 200
        gate.opened.clear()


def _rss_kib():
    with open(f"/proc/{os.getpid()}/status") as fh:
        return next(int(ln.split()[1]) for ln in fh if ln.startswith("VmRSS"))


def test_load_concurrent_requests_all_answered_with_the_same_routes(server, field):
    """240 /route requests from 8 clients between 12 pairs of nearby passable cells: every
    one answered 200, each pair's energy the same every time; the server's memory after
    240 requests within 40 MiB of that after 48."""
    base, _, _ = server
    rng = np.random.default_rng(7)
    cells = np.argwhere(field.passable)
    pairs = []
    while len(pairs) < 12:
        a = cells[rng.integers(len(cells))]
        b = a + rng.integers(-12, 13, size=2)
        if (0 <= b[0] < field.shape[0] and 0 <= b[1] < field.shape[1] and field.passable[b[0], b[1]]
                and (a != b).any()):
            pairs.append((cell_ll(field, *a), cell_ll(field, *b)))

    def one(i):
        a, b = pairs[i % len(pairs)]
        s, f = get(base, f"/route?start={a}&goal={b}&planner={EXACT}")
        return i % len(pairs), s, (f["properties"]["energy_j"] if s == 200 else f)

    with ThreadPoolExecutor(8) as pool:
        first = list(pool.map(one, range(48)))
        rss48 = _rss_kib()
        rest = list(pool.map(one, range(48, 240)))
    rss240 = _rss_kib()
    got = first + rest
    assert [s for _, s, _ in got] == [200] * 240, [r for r in got if r[1] != 200][:3]
    energy: dict = {}
    for k, _, e in got:
        assert energy.setdefault(k, e) == pytest.approx(e, rel=1e-9)
    assert rss240 - rss48 < 40 * 1024, (rss48, rss240)


def test_api_description_vehicles_planners_and_page_files(server):
    base, _, _ = server
    s, api = get(base, "/openapi.json")
    assert s == 200 and api["openapi"].startswith("3.") and {"/route", "/tour", "/matrix"} <= set(api["paths"])
    s, v = get(base, "/vehicles")
    assert s == 200 and [x["name"] for x in v["vehicles"]] == list(of.VEHICLES)
    s, p = get(base, "/planners")
    assert s == 200 and p["planners"][0]["name"] == "EnergyAStar"
    s, page = get(base, "/")
    assert s == 200 and b"/static/leaflet/leaflet.js" in page and b"http" not in page.replace(b"/openapi", b"")
    for f in ("/static/leaflet/leaflet.js", "/static/leaflet/leaflet.css", "/static/leaflet/LICENSE", "/static/app.js"):
        assert get(base, f)[0] == 200, f
    s, png = get(base, "/terrain.png")
    assert s == 200 and png[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_core_does_not_import_the_service():
    code = ("import sys, ompl_field as of, ompl_field.cli as cli; cli.build_parser(); of.EnergyAStar; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('starlette', 'uvicorn') "
            "or m.startswith('ompl_field.serve')]; assert not bad, bad")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr


def test_serve_command_listens_on_localhost_plans_in_processes_and_refuses_bad_flags(server, pts, water, tmp_path):
    """``serve --processes``: the same answers as the threads' server (the refusals too,
    handed back from the worker processes); bad flags and a port in use are one line,
    exit 2; Ctrl-C ends it with 130."""
    p = run_cli("serve", "--demo", "--port", "70000")
    assert p.returncode == 2 and p.stderr.strip().splitlines() == [
        "ompl-field: error: --port must be in 0..65535, got 70000"]
    p = run_cli("serve", "--demo", "--vehicle", str(tmp_path / "v.toml"))
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "preset" in p.stderr
    proc = subprocess.Popen([sys.executable, "-m", "ompl_field.cli", "serve", "--demo", "--port", "0", "--processes",
                             "--workers", "2"],
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline()
        while line and "serving" not in line:
            line = proc.stderr.readline()
        assert "on http://127.0.0.1:" in line, line
        base = line.split(" on ", 1)[1].split("/ ", 1)[0]
        assert get(base, "/health")[1]["status"] == "ok" and get(base, "/health")[1]["processes"] is True
        route = f"/route?start={pts['G']}&goal={pts['F']}&planner={EXACT}"
        with ThreadPoolExecutor(2) as pool:  # both workers at once
            answers = list(pool.map(lambda b: get(b, route), [base, base, server[0]]))
        assert [s for s, _ in answers] == [200] * 3
        e = answers[2][1]["properties"]["energy_j"]
        assert [a[1]["properties"]["energy_j"] for a in answers[:2]] == [pytest.approx(e, rel=1e-9)] * 2
        s, body = get(base, f"/route?start={water}&goal={pts['F']}")
        assert s == 422 and body["error"]["kind"] == "impassable" and body["error"]["parameter"] == "start"
        # the port is taken now: a second server on it is one line, exit 2
        port = base.rsplit(":", 1)[1]
        p = run_cli("serve", "--demo", "--port", port)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "cannot listen" in p.stderr
        proc.send_signal(signal.SIGINT)
        assert proc.wait(120) == 130
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _children(pid):
    out = []
    for f in Path(f"/proc/{pid}/task").glob("*/children"):
        with contextlib.suppress(OSError):
            out += [int(p) for p in f.read_text().split()]
    return out


def test_serve_plans_in_processes_by_default_and_goes_on_in_threads_when_a_worker_dies(server, pts):
    """``serve`` plans routes in forked worker processes by default; a worker killed (as a
    crash or the OOM killer would) costs at most the request it was planning: the next
    routes are answered, the same as the threads' server's, planned in threads; the
    workers die with the server."""
    proc = subprocess.Popen([sys.executable, "-m", "ompl_field.cli", "serve", "--demo", "--port", "0", "--workers", "2"],
                            stderr=subprocess.PIPE, text=True)
    workers = []
    try:
        line = proc.stderr.readline()
        while line and "serving" not in line:
            line = proc.stderr.readline()
        base = line.split(" on ", 1)[1].split("/ ", 1)[0]
        assert get(base, "/health")[1]["processes"] is True
        workers = _children(proc.pid)
        assert len(workers) >= 2, workers
        route = f"/route?start={pts['G']}&goal={pts['F']}&planner={EXACT}"
        want = get(server[0], route)[1]["properties"]["energy_j"]
        os.kill(workers[0], signal.SIGKILL)
        answers = [get(base, route) for _ in range(3)]
        assert [s for s, _ in answers[1:]] == [200, 200], answers
        assert answers[0][0] == 200 or answers[0][1]["error"]["kind"] == "worker_died"
        assert all(b["properties"]["energy_j"] == pytest.approx(want, rel=1e-9) for s, b in answers if s == 200)
        assert get(base, "/health")[1]["processes"] is False
        proc.send_signal(signal.SIGINT)
        assert proc.wait(120) == 130
        for pid in workers[1:]:  # the surviving worker ends with the server
            for _ in range(100):
                if not Path(f"/proc/{pid}").exists() or "Z" in Path(f"/proc/{pid}/stat").read_text().split()[2]:
                    break
                threading.Event().wait(0.1)
            else:
                pytest.fail(f"worker {pid} outlived the server")
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.skipif(CHROMIUM is None or CHROMEDRIVER is None,
                    reason="Debian's chromium and chromium-driver are not installed here (.ci/run installs them)")
def test_page_in_chromium_click_two_points_and_see_the_route_and_its_energy(server, field, tmp_path):
    """Clicks the map at two demo points; the route's energy appears on the page, equal
    to the API's for the clicked points; a screenshot is kept in the test's tmp_path."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (the serve-test extra)")
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    base, _, _ = server
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,800", "--no-first-run",
              "--disable-background-networking", "--disable-extensions", f"--user-data-dir={tmp_path / 'profile'}"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    try:
        drv.get(base + "/")
        WebDriverWait(drv, 120).until(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-ready"))
        WebDriverWait(drv, 120).until(lambda d: d.execute_script(
            "var i = document.querySelector('.leaflet-image-layer'); return i && i.complete && i.naturalWidth > 0;"))
        p = of.datasets.demo_points(field)
        planner = drv.find_element(By.ID, "planner")
        planner.clear()
        planner.send_keys(EXACT)
        m = drv.find_element(By.ID, "map")
        for name in ("G", "F"):
            lon, lat = to_lonlat(field, [p[name][0]], [p[name][1]])
            x, y = drv.execute_script("var q = window.omplMap.latLngToContainerPoint([arguments[0], arguments[1]]);"
                                      "return [q.x, q.y];", float(lat[0]), float(lon[0]))
            ActionChains(drv).move_to_element_with_offset(m, x - m.rect["width"] / 2,
                                                          y - m.rect["height"] / 2).click().perform()
        WebDriverWait(drv, 300).until(lambda d: d.find_element(By.ID, "energy-A").get_attribute("data-energy-j"))
        cell = drv.find_element(By.ID, "energy-A")
        shown = float(cell.get_attribute("data-energy-j"))
        assert cell.text.endswith(" MJ") and float(cell.text.split()[0]) == pytest.approx(shown / 1e6, abs=5e-4)
        assert drv.find_element(By.ID, "length-A").text.endswith(" km")
        clicked = drv.execute_script("return window.omplState.points.map(function (p) {"
                                     "return p.lng.toFixed(6) + ',' + p.lat.toFixed(6); });")
        s, f = get(base, f"/route?start={clicked[0]}&goal={clicked[1]}&planner={EXACT}")
        assert s == 200 and f["properties"]["energy_j"] == pytest.approx(shown, rel=1e-9)
        assert drv.find_elements(By.CSS_SELECTOR, "path.leaflet-interactive")  # the route drawn
        shot = tmp_path / "serve-page.png"
        drv.save_screenshot(str(shot))
        assert shot.stat().st_size > 10_000
        errors = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
        assert errors == [], errors
    finally:
        drv.quit()


@pytest.mark.skipif(CHROMIUM is None or CHROMEDRIVER is None,
                    reason="Debian's chromium and chromium-driver are not installed here (.ci/run installs them)")
def test_page_in_chromium_reach_mode_draws_the_isochrones(server, field, tmp_path):
    """In reach mode a click at demo point G draws the isochrones at the page's budgets:
    the cells the page lists under each are the API's for the clicked point; a screenshot
    is kept in the test's tmp_path."""
    webdriver = pytest.importorskip("selenium.webdriver", reason="selenium is not installed (the serve-test extra)")
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    base, _, _ = server
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,800", "--no-first-run",
              "--disable-background-networking", "--disable-extensions", f"--user-data-dir={tmp_path / 'profile'}"):
        opts.add_argument(a)
    drv = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    try:
        drv.get(base + "/")
        WebDriverWait(drv, 120).until(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-ready"))
        drv.find_element(By.CSS_SELECTOR, "input[name=mode][value=reach]").click()
        assert drv.find_element(By.ID, "reach-controls").is_displayed()
        budgets = drv.find_element(By.ID, "budgets")
        budgets.clear()
        budgets.send_keys("20,60")
        p = of.datasets.demo_points(field)
        lon, lat = to_lonlat(field, [p["G"][0]], [p["G"][1]])
        x, y = drv.execute_script("var q = window.omplMap.latLngToContainerPoint([arguments[0], arguments[1]]);"
                                  "return [q.x, q.y];", float(lat[0]), float(lon[0]))
        m = drv.find_element(By.ID, "map")
        ActionChains(drv).move_to_element_with_offset(m, x - m.rect["width"] / 2, y - m.rect["height"] / 2).click().perform()
        WebDriverWait(drv, 300).until(lambda d: d.find_element(By.ID, "order").get_attribute("data-reach-cells"))
        shown = json.loads(drv.find_element(By.ID, "order").get_attribute("data-reach-cells"))
        (clicked,) = drv.execute_script("return window.omplState.points.map(function (p) {"
                                        "return p.lng.toFixed(6) + ',' + p.lat.toFixed(6); });")
        s, fc = get(base, f"/reach?source={clicked}&budgets=2e7,6e7")
        assert s == 200 and shown == [f["properties"]["cells"] for f in fc["features"]]
        assert 0 < shown[0] < shown[1]
        assert drv.find_elements(By.CSS_SELECTOR, "path.leaflet-interactive")  # the polygons drawn
        drv.save_screenshot(str(tmp_path / "serve-reach.png"))
        errors = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
        assert errors == [], errors
    finally:
        drv.quit()


def test_every_file_of_the_page_is_package_data():
    """pyproject's package-data globs take every file under serve/static (an install
    without them would serve a page with no script)."""
    import fnmatch

    try:
        import tomllib
    except ImportError:  # Python 3.10
        import tomli as tomllib
    root = Path(__file__).resolve().parents[1]
    globs = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["ompl_field.serve"]
    pkg = root / "ompl_field" / "serve"
    files = [p.relative_to(pkg).as_posix() for p in (pkg / "static").rglob("*") if p.is_file()]
    assert {"static/index.html", "static/app.js", "static/leaflet/leaflet.js", "static/leaflet/LICENSE"} <= set(files)
    assert [f for f in files if not any(fnmatch.fnmatch(f, g) and f.count("/") == g.count("/") for g in globs)] == []
