"""`biped-adrc view` and `simulate --meshcat`: real meshcat servers, real headless Chromium.

The page is looked at, not parsed: a screenshot must show the robots in their colours
(biped_adrc.report.palette: reference blue, first run red, second run green), two instants of the
animation must differ, the whole robot must be inside the window and the reference ghost
must let what is behind it show through. Chromium is Debian's `chromium`, driven through
the playwright package.
"""

from __future__ import annotations

import io
import json
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from biped_adrc.apps import cli
from biped_adrc.apps.view import load_runs
from biped_adrc.core import loop
from biped_adrc.core.logs import open_log
from biped_adrc.core.logs.runlog import RunLog
from biped_adrc.report import figures, palette
from biped_adrc.report import runs as report
from biped_adrc.run.scenario import Scenario, build
from biped_adrc.visual import animation, scene, server
from biped_adrc.visual.display_model import DisplayModel
from biped_adrc.visual.geometry import visual_geometry

VIEWPORT = {"width": 800, "height": 600}
WIDE = {"width": 1280, "height": 800}      # the window of the issue where the torso was cut off
MIN_PIXELS = 300        # robot-coloured pixels a view of the robot has (thousands at 800 x 600)
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A GPI+ADRC run and a super-twisting+PID run of 1 s, logged as NPZ (as simulate --log)."""
    d = tmp_path_factory.mktemp("runs")
    scenario = Scenario.load(None, {"duration": 1.0})
    gpi, st = d / "gpi.npz", d / "st.npz"
    loop.run(build(scenario), log_path=gpi)
    loop.run(build(scenario, observer="st", controller="pid"), log_path=st)
    return gpi, st


@pytest.fixture
def meshcat_server():
    proc, zmq_url, web_url = server.start_server()
    yield zmq_url, web_url
    proc.kill()
    proc.wait()


class Page:
    """A Chromium page that records console errors and page errors."""

    def __init__(self, browser, url: str, viewport: dict = VIEWPORT):
        self.page = browser.new_page(viewport=viewport)
        self.errors: list[str] = []
        self.page.on("console", self._console)
        self.page.on("pageerror", lambda e: self.errors.append(f"page error: {e}"))
        self.page.goto(url)
        self.page.wait_for_selector("canvas")

    def _console(self, m) -> None:
        # The browser asks every server for /favicon.ico; meshcat's has none (not the page's doing).
        if m.type == "error" and not m.location.get("url", "").endswith("/favicon.ico"):
            self.errors.append(f"console {m.type}: {m.text} at {m.location.get('url')}")

    def at(self, t: float, save: Path | None = None) -> np.ndarray:
        """Screenshot (RGB array; also a PNG at ``save``) with the animation paused at run time ``t``."""
        self.page.evaluate(f"() => {{ viewer.animator.pause(); viewer.animator.seek({t}); }}")
        # Two animation frames drawn after the seek (however slow the machine), then a little more.
        self.page.evaluate("() => new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)))")
        self.page.wait_for_timeout(100)
        png = self.page.screenshot()
        if save is not None:
            save.write_bytes(png)
        return decode(png)

    def playback_controls(self) -> list[str]:
        """The controllers of meshcat's Animations > default folder (play, pause, ...)."""
        return self.page.evaluate("""() => viewer.gui.__folders.Animations.__folders["default"]
                                             .__controllers.map(c => c.property)""")

    def close(self):
        self.page.close()


def loaded_frame(page: Page, t: float) -> tuple[np.ndarray, list[str]]:
    """Once the page holds the whole animation (over 0.9 s): its frame at run time ``t`` and
    the page's errors; the page is closed."""
    page.page.wait_for_function("() => viewer.animator.duration > 0.9")
    img = page.at(t)
    errors = page.errors
    page.close()
    return img, errors


def decode(png: bytes) -> np.ndarray:
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def red(img):       # the first run (scene.RUN_RGBA[0]) under meshcat's lights
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 150) & (g < 80) & (b < 80)


def green(img):     # the second run
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (g > 110) & (r < 90) & (b < 90)


def blue(img):      # the translucent reference ghost over the pale background
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (b > 170) & (b - r > 80) & (b - g > 40)


def _cli(argv, capsys):
    code = cli.main(argv)
    out, err = capsys.readouterr()
    return code, out, err


# --- the static page ------------------------------------------------------------------------
def test_html_page_shows_the_reference_and_both_runs_walking(runs, browser, tmp_path, capsys):
    gpi, st = runs
    out = tmp_path / "view.html"
    code, stdout, err = _cli(["view", str(gpi), str(st), "--html", str(out)], capsys)
    assert code == 0, err
    assert "reference (blue), gpi+adrc (red), st+pid (green)" in stdout
    html = out.read_text()
    assert re.search(r"<script[^>]*\bsrc=|<link[^>]*\bhref=", html) is None       # nothing fetched
    page = Page(browser, out.as_uri())
    page.page.wait_for_function("() => viewer.animator.duration > 0.9")
    first, later = page.at(0.0, tmp_path / "t0.png"), page.at(0.5, tmp_path / "t05.png")
    controls = page.playback_controls()
    errors = page.errors
    page.close()
    assert errors == []
    assert {"play", "pause", "reset", "time", "timeScale"} <= set(controls)
    assert first.std() > 10, "blank canvas"
    for name, mask in (("red run", red), ("green run", green), ("blue reference", blue)):
        assert mask(first).sum() > MIN_PIXELS, f"no {name} on the page"
    moved = (red(first) != red(later)).sum()
    assert moved > MIN_PIXELS, f"the robot does not move between t=0 and t=0.5 s ({moved} pixels changed)"


def test_html_page_opens_without_any_server(runs, browser, tmp_path, capsys):
    """The page is self-contained: the server that exported it is gone when it is opened."""
    gpi, _ = runs
    out = tmp_path / "alone.html"
    assert _cli(["view", str(gpi), "--html", str(out), "--no-reference", "--quiet"], capsys)[0] == 0
    page = Page(browser, out.as_uri())
    img, errors = loaded_frame(page, 0.25)
    assert errors == []
    assert red(img).sum() > MIN_PIXELS and blue(img).sum() < MIN_PIXELS      # the axes' z line is blue too


def _css_rgb(rgb) -> str:
    """A palette colour as the browser's computed style writes it."""
    return "rgb({}, {}, {})".format(*(int(round(255 * c)) for c in rgb))


def test_html_page_has_a_legend_and_a_title_naming_the_runs(runs, browser, tmp_path, capsys):
    gpi, st = runs
    out = tmp_path / "legend.html"
    assert _cli(["view", str(gpi), str(st), "--html", str(out), "--quiet"], capsys)[0] == 0
    page = Page(browser, out.as_uri())              # from disk: the legend is in the file itself
    title = page.page.title()
    labels = page.page.locator("#legend .label").all_inner_texts()
    swatches = page.page.eval_on_selector_all("#legend .entry > span:first-child",
                                              "els => els.map(e => getComputedStyle(e).backgroundColor)")
    box = page.page.locator("#legend").bounding_box()
    errors = page.errors
    page.close()
    assert errors == []
    assert title == "biped-adrc view: gpi+adrc, st+pid"
    assert labels == ["reference", "gpi+adrc", "st+pid"]
    assert swatches == [_css_rgb(c) for c in (palette.REFERENCE, palette.run_color(0), palette.run_color(1))]
    assert box is not None and box["width"] > 50 and box["height"] > 40


def test_runs_are_named_observer_plus_controller_as_in_the_report(runs, tmp_path):
    gpi, st = runs
    log = open_log(gpi)
    bare = tmp_path / "bare_meta.npz"           # a log whose meta names no plugins: its file name
    RunLog.from_arrays(log.arrays, {k: v for k, v in log.meta.items() if k != "plugins"}, []).save(bare)
    paths = [str(gpi), str(st), str(gpi), str(bare)]
    assert list(load_runs(paths)) == ["gpi+adrc", "st+pid", "gpi+adrc (2)", "bare_meta"]
    assert list(load_runs(paths)) == list(report.open_runs(paths)[0])


def test_view_and_report_draw_with_one_palette():
    labels = ["gpi+adrc", "st+adrc", "st+pid", "hosm+adrc"]
    assert figures.run_colors(labels) == {label: scene.run_color(i)[:3] for i, label in enumerate(labels)}
    assert tuple(figures.REFERENCE_COLOR) == scene.REFERENCE_RGBA[:3] == palette.REFERENCE
    assert scene.REFERENCE_RGBA[3] == palette.GHOST_OPACITY < 1


def _robot_pixels(img):
    return red(img) | green(img) | blue(img)


@pytest.mark.parametrize("count", [1, 2])
def test_the_whole_robot_is_inside_a_1280x800_window(runs, browser, tmp_path, capsys, count):
    out = tmp_path / "wide.html"
    assert _cli(["view", *map(str, runs[:count]), "--html", str(out), "--quiet"], capsys)[0] == 0
    page = Page(browser, out.as_uri(), WIDE)
    page.page.wait_for_function("() => viewer.animator.duration > 0.9")
    page.page.evaluate("() => document.getElementById('legend').remove()")     # its swatches are robot-coloured
    shots = [page.at(t) for t in (0.0, 0.5, 1.0)]
    page.close()
    edge = 4
    for img in shots:
        rows = np.nonzero(_robot_pixels(img).any(axis=1))[0]
        cols = np.nonzero(_robot_pixels(img).any(axis=0))[0]
        assert rows.size and cols.size, "no robot on the page"
        # The torso's top is the robots' highest point: the topmost robot-coloured row.
        assert rows.min() >= edge, f"the torso is cut off at the top (robot pixels in row {rows.min()})"
        assert rows.max() < WIDE["height"] - edge and cols.min() >= edge and cols.max() < WIDE["width"] - edge


_IN_GHOST = """o => {
    for (let p = o; p; p = p.parent)
        if (p.name === "reference" && p.parent && p.parent.name === "runs") return !!o.material;
    return false;
}"""


def _change_ghost(page: Page, change: str) -> None:
    """Run ``change`` (JavaScript on ``o``) on every mesh of the reference ghost, and redraw."""
    page.page.evaluate(f"() => {{ const inGhost = {_IN_GHOST};"
                       f" viewer.scene.traverse(o => {{ if (inGhost(o)) {{ {change} }} }}); viewer.set_dirty(); }}")


def test_the_reference_ghost_lets_what_is_behind_it_show_through(runs, browser, tmp_path, capsys):
    out = tmp_path / "ghost.html"
    assert _cli(["view", str(runs[0]), "--html", str(out), "--no-forces", "--quiet"], capsys)[0] == 0
    page = Page(browser, out.as_uri())
    page.page.wait_for_function("() => viewer.animator.duration > 0.9")
    page.page.evaluate("() => document.getElementById('legend').remove()")
    ghost = page.at(0.3)
    _change_ghost(page, "o.material.opacity = 1; o.material.transparent = false;")
    opaque = page.at(0.3)
    _change_ghost(page, "o.visible = false;")
    behind = page.at(0.3)
    page.close()
    # Where the ghost is drawn, its pixel is opacity * (the opaque ghost) + (1 - opacity) * (what is behind).
    covered = np.abs(opaque - behind) >= 60
    alpha = (ghost - behind)[covered] / (opaque - behind)[covered]
    assert alpha.size > MIN_PIXELS
    assert np.median(alpha) == pytest.approx(palette.GHOST_OPACITY, abs=0.1)
    r, b = behind[..., 0], behind[..., 2]
    ground = (r - b > 8) & (r > 140) & (r < 225)             # the slab's warm grey, not the bluish background
    over_ground = covered & ground[..., None]
    assert over_ground.sum() > MIN_PIXELS, "the ghost does not overlap the ground"
    blended = (ghost - behind)[over_ground] / (opaque - behind)[over_ground]
    assert np.median(blended) == pytest.approx(palette.GHOST_OPACITY, abs=0.1)


def _rows_of(source: Path, path: Path, rows: int) -> Path:
    log = open_log(source)
    RunLog.from_arrays({k: v[:rows] for k, v in log.arrays.items()}, log.meta, []).save(path)
    return path


def test_one_frame_is_said_in_the_singular(runs, tmp_path, capsys):
    one = _rows_of(runs[0], tmp_path / "one_row.npz", 1)
    code, out, err = _cli(["view", str(one), "--html", str(tmp_path / "one.html")], capsys)
    assert code == 0, err
    assert "; 1 frame at 50 fps" in out and "frames" not in out


# --- a running meshcat server ---------------------------------------------------------------
def test_view_draws_into_a_running_server(runs, browser, meshcat_server, capsys):
    zmq_url, web_url = meshcat_server
    gpi, _ = runs
    code, out, err = _cli(["view", str(gpi), "--zmq-url", zmq_url], capsys)
    assert code == 0, err
    assert web_url in out
    page = Page(browser, web_url)
    img, errors = loaded_frame(page, 0.3)
    assert errors == []
    assert red(img).sum() > MIN_PIXELS and blue(img).sum() > MIN_PIXELS


def test_simulate_meshcat_draws_live_in_real_time_and_changes_nothing(browser, meshcat_server, tmp_path):
    """Checked by bounds that no load on the machine can break: a paced tick never starts before
    its deadline, so the run is never faster than real time; its first frames reach the page
    while it still runs (it lasts at least ``duration`` after them)."""
    zmq_url, web_url = meshcat_server
    page = Page(browser, web_url)
    arrivals: list[float] = []
    page.page.on("websocket", lambda ws: ws.on("framereceived", lambda _: arrivals.append(time.perf_counter())))
    page.page.reload()                 # the socket is opened after the listener is in place
    page.page.wait_for_selector("canvas")
    live, plain, said = tmp_path / "live.npz", tmp_path / "plain.npz", tmp_path / "live.json"
    duration = 2.0
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "biped_adrc.apps.cli", "simulate", "--meshcat", "--zmq-url", zmq_url,
                             "--duration", str(duration), "--log", str(live), "--json", str(said), "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    while proc.poll() is None and time.perf_counter() - t0 < 120:
        page.page.wait_for_timeout(100)     # lets the page take the frames as they come
    ended = time.perf_counter()
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    img, errors = loaded_frame(page, 0.5)
    assert errors == []
    assert red(img).sum() > MIN_PIXELS and blue(img).sum() > MIN_PIXELS
    said = json.loads(said.read_text())
    pacing = said["pacing"]
    assert pacing["clock"] == "realtime" and said["run"]["ticks"] == round(duration * pacing["rate_hz"]) + 1
    # Tick k starts no earlier than the first tick's clock reading + k T; the first start itself
    # is read a moment after that reading, hence the 10 % (an unpaced run is ~100x faster).
    assert pacing["achieved_rate_hz"] <= 1.1 * pacing["rate_hz"]
    # Live: the poses arrive as the run goes, not in one burst after it.
    assert len(arrivals) > 200
    assert arrivals[0] < ended, "no frame reached the page before the run ended"
    # Waiting for the wall clock does not change what the simulator computes.
    assert cli.main(["simulate", "--duration", str(duration), "--log", str(plain), "--quiet"]) == 0
    a, b = open_log(live), open_log(plain)
    for key in ("q_true", "q_hat", "u", "tip_forces"):
        np.testing.assert_array_equal(a[key], b[key])


def test_simulate_meshcat_with_its_own_server_waits_for_a_browser_and_stops_on_ctrl_c(browser, tmp_path):
    said = open(tmp_path / "stderr.txt", "w+")            # a file: a pipe nobody reads could fill and block it
    # Ctrl-C as a terminal delivers it: a suite started in the background of a script runs
    # with SIGINT ignored, which its children would inherit (and Python then keeps ignoring).
    proc = subprocess.Popen([sys.executable, "-m", "biped_adrc.apps.cli", "simulate", "--meshcat", "--duration", "0.3"],
                            stdout=subprocess.PIPE, stderr=said, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        line = proc.stdout.readline()
        assert line.startswith("meshcat: http://"), line + (tmp_path / "stderr.txt").read_text()
        url = line.split()[1]
        time.sleep(0.5)
        assert proc.poll() is None            # waiting for a browser, the run has not started
        page = Page(browser, url)
        table = proc.stdout.readline() + proc.stdout.readline()
        assert "run" in table                 # it ran once the page connected
        page.page.wait_for_function("() => viewer.animator.duration > 0.25")
        img = page.at(0.1)
        page.close()
        assert red(img).sum() > MIN_PIXELS
        time.sleep(0.5)
        assert proc.poll() is None            # keeps serving the scene
        proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(timeout=120)         # a bound on a hang, not a timing: the machine may be loaded
        except subprocess.TimeoutExpired:
            code = f"no exit 120 s after Ctrl-C; its stderr: {(tmp_path / 'stderr.txt').read_text()[-2000:]!r}"
        assert code == 0, code
    finally:
        if proc.poll() is None:
            proc.kill()
        said.close()
    port = int(url.split(":")[2].split("/")[0])
    with pytest.raises(OSError):
        socket.create_connection(("127.0.0.1", port), timeout=1).close()   # its server is gone


# --- bad input --------------------------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_no_server_at_the_zmq_url_is_one_line_saying_what_to_do(runs, capsys):
    url = f"tcp://127.0.0.1:{_free_port()}"
    code, out, err = _cli(["view", str(runs[0]), "--zmq-url", url], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"no meshcat server answers at {url}" in err and "meshcat-server" in err and "leave out --zmq-url" in err


def test_a_busy_port_is_one_line_saying_what_to_do(runs, tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        code, out, err = _cli(["view", str(runs[0]), "--port", str(port), "--html", str(tmp_path / "x.html")], capsys)
    assert code == 2
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"--port {port}: the port is busy" in err and "pick another --port" in err
    assert not (tmp_path / "x.html").exists()


def test_a_log_without_samples_is_one_line_and_exit_2(runs, tmp_path, capsys):
    log = open_log(runs[0])
    empty = tmp_path / "empty.npz"
    RunLog(1, log["q_true"].shape[1], log["u"].shape[1], log["tip_forces"].shape[1], log.meta).save(empty)
    for argv in ([str(empty)], [str(runs[0]), str(empty)]):
        code, out, err = _cli(["view", *argv, "--html", str(tmp_path / "x.html")], capsys)
        assert code == 2, err
        assert err.count("\n") == 1 and "Traceback" not in err
        assert f"{empty}: has no samples: the run never started" in err
    assert not (tmp_path / "x.html").exists()


@pytest.mark.parametrize("argv, said", [
    (["view", "missing.npz"], "missing.npz: run log not found"),
    (["view", "RUN", "--zmq-url", "tcp://127.0.0.1:6000", "--port", "7000"], "exclude each other"),
    (["view", "RUN", "--zmq-url", "nonsense"], "--zmq-url nonsense: not a ZeroMQ address"),
    (["view", "RUN", "--fps", "0"], "--fps 0.0: must be a positive number"),
])
def test_bad_arguments_are_one_line(runs, argv, said, capsys):
    argv = [str(runs[0]) if a == "RUN" else a for a in argv]
    code, out, err = _cli(argv, capsys)
    assert code == 2 and said in err and err.count("\n") == 1


# --- the pieces -------------------------------------------------------------------------------
def test_links_without_visuals_are_drawn_as_rods(tmp_path):
    import coal
    text = (ROOT / "urdf" / "planar_biped.urdf").read_text()
    bare = tmp_path / "bare.urdf"
    bare.write_text(re.sub(r"<visual>.*?</visual>", "", text, flags=re.S))
    model = DisplayModel.from_meta({"scenario": {"robot": {"urdf": str(bare)}}}).model
    geom = visual_geometry(model, bare, ("tip_L", "tip_R"))
    by_joint = {}
    for g in geom.geometryObjects:
        by_joint.setdefault(model.names[g.parentJoint], []).append(g)
    # thighs: hip to knee; shanks: knee to tip; torso: centre of mass to each hip.
    for joint, length in (("beta_L", 0.5), ("gamma_R", 0.5)):
        rods = [g for g in by_joint[joint] if isinstance(g.geometry, coal.Cylinder)]
        assert len(rods) == 1 and rods[0].geometry.halfLength == pytest.approx(length / 2)
    assert len([g for g in by_joint["alpha"] if isinstance(g.geometry, coal.Cylinder)]) == 2
    assert sum(isinstance(g.geometry, coal.Sphere) for g in geom.geometryObjects) == 2
    assert "x0" not in by_joint and "y0" not in by_joint     # the planar base joints have no length


def test_a_supported_torso_holds_the_base_where_the_plant_locked_it():
    from biped_adrc.model.plant import paper_initial_state
    exp = build(Scenario.load(None, {"duration": 0.05, "robot.torso": "supported", "actuation.mode": "joints"}))
    log = loop.run(exp)
    model = DisplayModel.from_meta(log.meta)
    q = model.pin_q(log["q_true"][-1])
    robot = model.robot
    q0, _ = paper_initial_state(robot)
    declared = robot.from_pin(q)
    np.testing.assert_allclose(declared[:3], q0[:3])                        # x0, y0, alpha: locked
    np.testing.assert_allclose(declared[3:], log["q_true"][-1])              # the joints: logged


def test_frames_sample_the_run_at_the_display_rate():
    t = np.arange(0, 201) * 0.005                 # 1 s at 200 Hz
    rows = animation.frame_ticks(t, 50.0)
    assert rows[0] == 0 and rows[-1] == 200 and len(rows) == 51
    np.testing.assert_allclose(t[rows], np.arange(51) / 50.0, atol=1e-9)
