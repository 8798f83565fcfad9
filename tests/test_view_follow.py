"""`biped-adrc view` of a walking run: the camera follows the torso, the feet leave footprints;
and `simulate --meshcat`'s live view follows it too.

The runs are the built-in paper scenario, which walks (its virtual base carries x0 forward
by metres), and the same scenario stepping in place (`reference.speed = 0`), logged with
`simulate --log`. What the view sends is read back from meshcat's animation and, as in
tests/test_view.py, from the exported page in Debian's headless `chromium`. The footprints
are checked against the tips' positions computed here from the log with Pinocchio.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from biped_adrc.apps import cli
from biped_adrc.apps.view import load_runs
from biped_adrc.core.logs import open_log
from biped_adrc.run.runner import run_scenario
from biped_adrc.run.scenario import Scenario
from biped_adrc.visual import footprints, live, server
from biped_adrc.visual.review import Review

ROOT = Path(__file__).resolve().parents[1]
WIDE = {"width": 1280, "height": 800}
DURATION = 3.0
LABEL = "gpi+adrc"
LANE_Y = -0.6           # the first run's lane, next to the reference's


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """A 3 s walk, the same scenario stepping in place, and a 1 s walk (as tests/test_view.py runs)."""
    d = tmp_path_factory.mktemp("follow")
    made = {"walk": d / "walk.npz", "in_place": d / "in_place.npz", "short": d / "short.npz"}
    for argv in (["--duration", str(DURATION), "--log", made["walk"]],
                 ["--duration", str(DURATION), "--set", "reference.speed=0", "--log", made["in_place"]],
                 ["--duration", "1", "--log", made["short"]]):
        assert cli.main(["simulate", *map(str, argv), "--quiet"]) == 0
    return made


@pytest.fixture(scope="module")
def viewer():
    with server.connect() as session:
        yield session.viewer


def _review(viewer, path: Path, **kwargs):
    runs = load_runs([str(path)])
    review = Review(viewer, runs, **kwargs)
    return review, review.animate(), runs[LABEL]


def _clips(anim) -> dict:
    return {path.lower(): clip for path, clip in anim.clips.items()}


def _shifts(anim) -> np.ndarray | None:
    """The scene's shift at every frame (-the camera's target), None when it is not animated."""
    clip = _clips(anim).get("/meshcat")
    return None if clip is None else np.array(clip.tracks["position"].values)


def _torso_x(log, times: np.ndarray) -> np.ndarray:
    t = np.asarray(log["t"]) - log["t"][0]
    return np.interp(times, t, log["q_true"][:, log.meta["coordinates"].index("x0")])


def expected_footprints(log) -> list[tuple[float, int, np.ndarray]]:
    """(time, tip, world position) of each footprint, from the log alone: touchdowns (the
    normal force over 5 % of the median positive one, lifted below 1 %), the tip's position
    from q_true through the URDF, none within footprints.RADIUS of one of the tip's own."""
    model = pin.buildModelFromUrdf(str(ROOT / "urdf" / "planar_biped.urdf"))
    data = model.createData()
    index = [model.joints[model.getJointId(c)].idx_q for c in log.meta["coordinates"]]
    frames = [model.getFrameId(tip) for tip in log.meta["tips"]]
    normal = log["tip_forces"][:, :, 2]
    scale = np.median(normal[normal > 0])
    found = []
    for k, frame in enumerate(frames):
        down, own = False, []
        for row, f in enumerate(normal[:, k]):
            if not down and f > 0.05 * scale:
                down = True
                q = pin.neutral(model)
                q[index] = log["q_true"][row]
                pin.framesForwardKinematics(model, data, q)
                p = data.oMf[frame].translation.copy() + [0.0, LANE_Y, 0.0]
                if all(np.hypot(*(p - o)[:2]) >= footprints.RADIUS for o in own):
                    found.append((float(log["t"][row] - log["t"][0]), k, p))
                    own.append(p)
            elif down and f < 0.01 * scale:
                down = False
    return sorted(found, key=lambda x: (x[0], x[1]))


# --- the camera ----------------------------------------------------------------------------
def test_the_camera_follows_the_torso_of_a_walking_run(logs, viewer):
    review, anim, log = _review(viewer, logs["walk"])
    x = log["q_true"][:, 0]
    assert x[-1] - x[0] > 3.0, "the paper scenario no longer walks"
    assert review.follow
    shifts = _shifts(anim)
    assert shifts is not None and len(shifts) == review.frames
    target = -shifts
    for node in ("/Grid", "/Axes"):
        np.testing.assert_allclose(_clips(anim)[node].tracks["position"].values, shifts)
    torso = _torso_x(log, review.times)
    assert target[0, 0] == pytest.approx(x[0], abs=0.05)           # starts on the initial x
    assert target[-1, 0] == pytest.approx(x[-1], abs=0.05)         # ends on the final x
    assert np.abs(target[:, 0] - torso).max() < 0.2                # with the torso all the way
    # Only x moves: the vertical target (and the lanes' middle) stay where they are.
    np.testing.assert_allclose(target[:, 1:], np.tile(target[0, 1:], (len(target), 1)), atol=1e-9)
    # Smoothed: the target's x changes its pace far less from frame to frame than the torso's.
    assert np.abs(np.diff(target[:, 0], 2)).max() < 0.2 * np.abs(np.diff(torso, 2)).max()
    assert np.all(np.diff(target[:, 0]) >= -1e-9)



def _live(viewer, monkeypatch, over: dict):
    """A run drawn live into the real server (in simulated time), with the camera's targets."""
    targets = []
    sent = live.shift_scene
    monkeypatch.setattr(live, "shift_scene", lambda node, centre: (targets.append(np.array(centre)), sent(node, centre)))
    view = live.LiveView(viewer, LABEL)
    run = run_scenario(Scenario.load(None, {"duration": DURATION, **over}), hooks=(view,))
    return view, np.array(targets), run.log


def test_the_live_view_follows_a_walking_run(viewer, monkeypatch):
    view, targets, log = _live(viewer, monkeypatch, {})
    x = log["q_true"][:, 0]
    assert view.following and len(targets) > 0.5 * view.drawn
    drawn = np.asarray(log["t"])[::view.every][-len(targets):] - log["t"][0]     # the draws that followed
    torso = _torso_x(log, drawn)
    # It starts where the first framing looked, the torso then at its edge, and glides onto
    # it; then it stays on it, with no lag on the steady walk (the filter predicts with the
    # walk's speed).
    assert targets[0, 0] - view.offset < torso[0] - 1.0
    late = drawn > drawn[0] + 1.2
    assert np.abs(targets[late, 0] - torso[late] - view.offset).max() < 0.1
    assert targets[-1, 0] == pytest.approx(x[-1] + view.offset, abs=0.1)
    np.testing.assert_allclose(targets[:, 1:], np.tile(targets[0, 1:], (len(targets), 1)), atol=1e-9)
    assert np.abs(np.diff(targets[late, 0], 2)).max() < 0.5 * np.abs(np.diff(torso[late], 2)).max()


def test_the_live_view_of_a_run_in_place_does_not_move(viewer, monkeypatch):
    view, targets, log = _live(viewer, monkeypatch, {"reference.speed": 0})
    assert not view.following and len(targets) == 0 and view.drawn > 50

def test_a_run_that_stays_in_place_keeps_the_fixed_framing(logs, viewer):
    for name in ("in_place", "short"):               # short: 1 s of the walk, 1.4 m, fits in one framing
        review, anim, log = _review(viewer, logs[name])
        assert not review.follow, name
        assert not {"/meshcat", "/Grid", "/Axes"} & set(_clips(anim)), name     # the scene is not moved
        fixed, _, _ = _review(viewer, logs[name], follow=False)
        np.testing.assert_array_equal(review.targets, fixed.targets)
        np.testing.assert_allclose(review.targets, np.tile(review.targets[0], (review.frames, 1)))
    log = open_log(logs["in_place"])
    assert np.ptp(log["q_true"][:, 0]) < 0.05
    # Its feet come down on the same few spots again and again: one footprint for each.
    review, _, _ = _review(viewer, logs["in_place"])
    expected = expected_footprints(log)
    got = review.footprints[LABEL]
    assert [fp.tip for fp in got] == [k for _, k, _ in expected]
    np.testing.assert_allclose([fp.position[:2] for fp in got], [p[:2] for _, _, p in expected], atol=0.003)
    assert len(got) < 15                  # 3 s of stepping: 26 touchdowns


def test_follow_can_be_forced_on_and_off(logs, viewer):
    review, anim, _ = _review(viewer, logs["in_place"], follow=True)
    assert review.follow and _shifts(anim) is not None
    review, anim, log = _review(viewer, logs["walk"], follow=False)
    assert not review.follow and _shifts(anim) is None
    assert review.targets[0, 0] == pytest.approx((log["q_true"][0, 0] + log["q_true"][-1, 0]) / 2, abs=0.6)


def test_follow_is_a_flag_of_view(logs, tmp_path, capsys):
    for flag in ("--follow", "--no-follow", "--no-footprints"):
        assert cli.main(["view", str(logs["walk"]), flag, "--html", str(tmp_path / "x.html"), "--quiet"]) == 0
    capsys.readouterr()
    with pytest.raises(SystemExit):
        cli.main(["view", "--help"])
    said = " ".join(capsys.readouterr().out.split())
    assert "--follow " in said and "--no-follow " in said and "first run's torso" in said and "--no-footprints" in said
    with pytest.raises(SystemExit) as stopped:
        cli.main(["view", str(logs["walk"]), "--follow", "--no-follow"])
    assert stopped.value.code == 2 and "not allowed with argument --follow" in capsys.readouterr().err


# --- the footprints ------------------------------------------------------------------------
def test_footprints_are_where_the_tips_touched_down(logs, viewer):
    review, anim, log = _review(viewer, logs["walk"])
    expected = expected_footprints(log)
    got = review.footprints[LABEL]
    assert len(expected) >= 6, "fewer steps than a 3 s walk takes"
    assert len(got) == len(expected)
    for fp, (t, k, p) in zip(got, expected):
        assert fp.tip == k
        np.testing.assert_allclose(fp.position[:2], p[:2], atol=0.003)
        assert fp.position[2] == 0.0                                   # on the ground ([contact] ground_height)
        assert review.times[fp.frame] >= t - 1e-9 and (fp.frame == 0 or review.times[fp.frame - 1] < t)
    xs = sorted(p[0] for _, _, p in expected)
    assert xs[-1] - xs[0] > 3.0                                        # along the whole walk
    visible = {path.lower(): clip.tracks["visible"] for path, clip in anim.clips.items()
               if path.lower().startswith(f"/meshcat/footprints/{LABEL}/")}
    assert len(visible) == len(got)
    last = review.frames - 1
    for fp, track in zip(got, visible.values()):
        keys = dict(zip(track.frames, track.values))
        assert keys[last] is True and keys[fp.frame] is True and keys[0] is (fp.frame == 0)


def test_footprints_take_the_legs_colours_from_the_urdf(logs, viewer):
    review, _, _ = _review(viewer, logs["walk"])
    track = next(tr for tr in review.tracks if tr.label == LABEL)
    assert track.ghost.model.tip_colors() == [pytest.approx((0.2, 0.45, 0.85)), pytest.approx((0.85, 0.35, 0.2))]


# --- the page --------------------------------------------------------------------------------
def _decode(png: bytes) -> np.ndarray:
    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)


def _red(img):
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (r > 150) & (g < 80) & (b < 80)


_STATE = """() => {
    const root = viewer.scene_tree.children["meshcat"];
    const marks = root.children["footprints"] ? root.children["footprints"].children[%r] : undefined;
    const prints = marks ? Object.entries(marks.children).map(([name, node]) =>
        ({name: name, visible: node.object.visible, at: node.object.position.toArray()})) : [];
    return {shift: root.object.position.toArray(), camera: viewer.camera.position.length(), prints: prints};
}""" % LABEL


def _at(page, t: float):
    """The page paused at run time ``t``: its screenshot, the scene's shift and footprints."""
    page.evaluate(f"() => {{ viewer.animator.pause(); viewer.animator.seek({t}); }}")
    page.evaluate("() => new Promise(done => requestAnimationFrame(() => requestAnimationFrame(done)))")
    page.wait_for_timeout(100)
    return _decode(page.screenshot()), page.evaluate(_STATE)


def _page(browser, logs, tmp_path, capsys, name: str):
    out = tmp_path / f"{name}.html"
    assert cli.main(["view", str(logs[name]), "--html", str(out), "--quiet"]) == 0
    capsys.readouterr()
    page = browser.new_page(viewport=WIDE)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(out.as_uri())
    page.wait_for_selector("canvas")
    page.wait_for_function(f"() => viewer.animator.duration > {DURATION - 0.1}")
    page.evaluate("() => document.getElementById('legend').remove()")
    return page, errors


def test_the_page_follows_the_walk_and_shows_its_footprints(logs, browser, tmp_path, capsys):
    log = open_log(logs["walk"])
    expected = expected_footprints(log)
    page, errors = _page(browser, logs, tmp_path, capsys, "walk")
    shots = {t: _at(page, t) for t in (0.0, 1.5, DURATION)}
    page.close()
    assert errors == []
    for t, (img, state) in shots.items():
        target_x = -state["shift"][0]
        assert target_x == pytest.approx(_torso_x(log, np.array([t]))[0], abs=0.2 if 0 < t < DURATION else 0.05)
        # The robot is on the page, whole, at its usual size: the camera did not back off to take in 4 m.
        rows = np.nonzero(_red(img).any(axis=1))[0]
        cols = np.nonzero(_red(img).any(axis=0))[0]
        assert _red(img).sum() > 10_000, f"t={t}: the robot is small or gone"     # ~17 000 framed alone, 4 000-7 000 with the whole walk
        assert rows.min() > 4 and rows.max() < WIDE["height"] - 4 and cols.min() > 4 and cols.max() < WIDE["width"] - 4
        assert state["camera"] < 2.5
        # Footprints: every touchdown, at its place, shown from its time on.
        assert len(state["prints"]) == len(expected)
        for mark, (t_down, k, p) in zip(sorted(state["prints"], key=lambda m: int(m["name"].rsplit("_", 1)[1])),
                                        expected):
            assert mark["name"].startswith(log.meta["tips"][k])
            np.testing.assert_allclose(mark["at"][:2], p[:2], atol=0.003)
            assert mark["visible"] == (t_down <= t), (t, mark)
    assert not any(m["visible"] for m in shots[0.0][1]["prints"])
    assert all(m["visible"] for m in shots[DURATION][1]["prints"])


def test_the_page_of_a_run_in_place_does_not_move_the_scene(logs, browser, tmp_path, capsys):
    page, errors = _page(browser, logs, tmp_path, capsys, "in_place")
    states = [_at(page, t)[1] for t in (0.0, 1.5, DURATION)]
    page.close()
    assert errors == []
    assert states[0]["shift"] == states[1]["shift"] == states[2]["shift"]
