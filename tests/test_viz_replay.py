"""Meshcat HTML replays: the exported file, its embedded recording, and (marked
``browser``) the page rendered by headless Chromium."""

from __future__ import annotations

import base64
import re
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from _sim_log import make_puma_log
from pydrake.multibody.plant import MultibodyPlant

from drake_singular import add_planar_3r
from drake_singular.viz.replay import check_self_contained, write_replay_html

FPS = 32
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
PUMA_LINKS = ["base"] + [f"link{i}" for i in range(1, 7)]


# --- a minimal msgpack reader, for the commands StaticHtml embeds as data: URLs ----


def _unpack(data: bytes, i: int = 0):
    """Decodes one msgpack value at ``data[i]``; returns (value, next index)."""
    b = data[i]
    i += 1

    def take(n):
        return data[i : i + n], i + n

    def unsigned(n):
        return int.from_bytes(data[i : i + n], "big"), i + n

    if b <= 0x7F:
        return b, i
    if b >= 0xE0:
        return b - 0x100, i
    if 0x80 <= b <= 0x8F:
        return _unpack_map(data, i, b & 0x0F)
    if 0x90 <= b <= 0x9F:
        return _unpack_array(data, i, b & 0x0F)
    if 0xA0 <= b <= 0xBF:
        raw, i = take(b & 0x1F)
        return raw.decode(), i
    if b == 0xC0:
        return None, i
    if b in (0xC2, 0xC3):
        return b == 0xC3, i
    if b in (0xC4, 0xC5, 0xC6):  # bin 8/16/32
        n, i = unsigned(1 << (b - 0xC4))
        raw, i = take(n)
        return raw, i
    if b in (0xC7, 0xC8, 0xC9):  # ext 8/16/32: keep the payload
        n, i = unsigned(1 << (b - 0xC7))
        raw, i = take(n + 1)
        return raw[1:], i
    if b == 0xCA:
        raw, i = take(4)
        return struct.unpack(">f", raw)[0], i
    if b == 0xCB:
        raw, i = take(8)
        return struct.unpack(">d", raw)[0], i
    if 0xCC <= b <= 0xCF:
        return unsigned(1 << (b - 0xCC))
    if 0xD0 <= b <= 0xD3:
        n = 1 << (b - 0xD0)
        return int.from_bytes(data[i : i + n], "big", signed=True), i + n
    if 0xD4 <= b <= 0xD8:  # fixext 1..16
        raw, i = take((1 << (b - 0xD4)) + 1)
        return raw[1:], i
    if b in (0xD9, 0xDA, 0xDB):
        n, i = unsigned(1 << (b - 0xD9))
        raw, i = take(n)
        return raw.decode(), i
    if b in (0xDC, 0xDD):
        n, i = unsigned(2 if b == 0xDC else 4)
        return _unpack_array(data, i, n)
    if b in (0xDE, 0xDF):
        n, i = unsigned(2 if b == 0xDE else 4)
        return _unpack_map(data, i, n)
    raise ValueError(f"msgpack type byte {b:#x} not handled")


def _unpack_array(data, i, n):
    out = []
    for _ in range(n):
        value, i = _unpack(data, i)
        out.append(value)
    return out, i


def _unpack_map(data, i, n):
    out = {}
    for _ in range(n):
        key, i = _unpack(data, i)
        out[key], i = _unpack(data, i)
    return out, i


def embedded_commands(html: str) -> list[dict]:
    """The meshcat commands the page replays on load, decoded."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [_unpack(base64.b64decode(blob))[0] for blob in blobs]


def animation_of(html: str) -> dict:
    (command,) = [c for c in embedded_commands(html) if c.get("type") == "set_animation"]
    return command


def tracks(animation: dict, path: str) -> dict:
    """{track name: [(frame, value), ...]} of the clip animating ``path``."""
    (entry,) = [a for a in animation["animations"] if a["path"] == path]
    return {
        track["name"]: [(key["time"], key["value"]) for key in track["keys"]]
        for track in entry["clip"]["tracks"]
    }


# --- fixtures --------------------------------------------------------------------


@pytest.fixture(scope="module")
def log():
    return make_puma_log()


@pytest.fixture(scope="module")
def replay(log, tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "puma_replay.html"
    start = time.perf_counter()
    out = write_replay_html(log, path, fps=FPS)
    return out, time.perf_counter() - start


def n_frames(log) -> int:
    return int(np.floor((log["t"][-1] - log["t"][0]) * FPS + 1e-9)) + 1


# --- the exported file -----------------------------------------------------------


def test_replay_file_is_self_contained(replay):
    path, _ = replay
    assert path.is_file()
    html = path.read_text(encoding="utf-8")
    # Meshcat's JavaScript (≈ 2.2 MB) is embedded, not linked.
    assert path.stat().st_size > 1_000_000
    assert check_self_contained(html) == []
    assert not re.search(r"""<script\b[^>]*\bsrc\s*=\s*["']?(https?:)?//""", html, re.I)
    assert not re.search(r"""<link\b[^>]*\bhref\s*=\s*["']?(https?:)?//""", html, re.I)
    assert not re.search(r"""@import\s+(url\()?["']?https?://""", html, re.I)


def test_recording_animates_every_link_at_every_frame(replay, log):
    path, _ = replay
    animation = animation_of(path.read_text(encoding="utf-8"))
    animated = {a["path"] for a in animation["animations"]}
    for link in PUMA_LINKS:
        assert f"/drake/visualizer/puma560/{link}" in animated
    link6 = tracks(animation, "/drake/visualizer/puma560/link6")
    frames = [frame for frame, _ in link6[".position"]]
    assert frames == list(range(n_frames(log)))  # 1.5 s at 32 fps: frames 0 … 48
    # The parents of link6 (/drake/visualizer/puma560) have identity poses, so the
    # animated position is p_WE in Drake's world (meshcat turns z-up to y-up above).
    frame_t = log["t"][0] + np.array(frames) / FPS
    p_expected = np.stack([np.interp(frame_t, log["t"], log["p_WE"][:, i]) for i in range(3)], 1)
    p_recorded = np.array([value for _, value in link6[".position"]])
    # q is interpolated, not p, so a small chordal difference is allowed.
    assert np.max(np.linalg.norm(p_recorded - p_expected, axis=1)) < 1e-3
    assert np.ptp(p_recorded, axis=0).max() > 0.1  # the wrist moved > 10 cm
    options = animation["options"]
    assert options["play"] is True
    assert options["loopMode"] == 2201  # THREE.LoopRepeat
    assert options["repetitions"] >= 1000


def test_singular_direction_arrow_follows_active_flags(replay, log):
    path, _ = replay
    animation = animation_of(path.read_text(encoding="utf-8"))
    wrist = tracks(animation, "/replay/singular_directions/wrist/rotation")
    visible = dict(wrist[".visible"])
    frame_t = log["t"][0] + np.arange(n_frames(log)) / FPS
    index = np.searchsorted(log["t"], frame_t, side="right") - 1
    expected = log["active"][index, 2].astype(bool)
    assert 0 < expected.sum() < expected.size  # the log crosses the wrist band
    assert [visible[k] for k in range(expected.size)] == expected.tolist()
    # While visible, the arrow sits at the wrist centre.
    arrow_at = dict(wrist[".position"])
    link6_at = dict(tracks(animation, "/drake/visualizer/puma560/link6")[".position"])
    for k in np.flatnonzero(expected):
        assert np.allclose(arrow_at[k], link6_at[k], atol=1e-6)
    # The elbow and overhead are never active in this log: their arrows stay hidden.
    for name in ("elbow", "overhead"):
        hidden = tracks(animation, f"/replay/singular_directions/{name}/translation")
        assert not any(value for _, value in hidden[".visible"])


def test_a_3s_log_exports_in_a_few_seconds(log, tmp_path):
    slow = dict(log)
    slow["t"] = 2.0 * log["t"]  # the same motion over 3 s
    start = time.perf_counter()
    path = write_replay_html(slow, tmp_path / "slow.html", fps=FPS)
    elapsed = time.perf_counter() - start
    assert elapsed < 10.0, f"export took {elapsed:.1f} s"
    frames = tracks(animation_of(path.read_text()), "/drake/visualizer/puma560/link6")
    assert len(frames[".position"]) == 97  # 3 s at 32 fps, both ends included


def test_replay_of_a_saved_npz_log(log, tmp_path):
    np.savez(tmp_path / "log.npz", **log)
    with np.load(tmp_path / "log.npz") as saved:
        path = write_replay_html(saved, tmp_path / "from_npz.html", fps=8)
    animation = animation_of(path.read_text())
    assert len(tracks(animation, "/drake/visualizer/puma560/link6")[".position"]) == 13
    assert "/replay/singular_directions/wrist/rotation" in {
        a["path"] for a in animation["animations"]
    }


def test_planar_3r_replay(tmp_path):
    plant = MultibodyPlant(0.0)
    add_planar_3r(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    t = np.linspace(0.0, 1.0, 101)
    q = np.stack([0.3 + 0.5 * t, 0.8 - 0.4 * t, -0.6 + 0.3 * t], axis=1)
    p = []
    for qk in q:
        plant.SetPositions(context, qk)
        p.append(plant.GetBodyByName("ee").EvalPoseInWorld(context).translation())
    log = {"t": t, "q": q, "p_WE": np.array(p), "robot": "planar_3r"}
    path = write_replay_html(log, tmp_path / "r3.html", fps=20)
    animation = animation_of(path.read_text())
    ee = tracks(animation, "/drake/visualizer/planar_3r/ee")
    assert len(ee[".position"]) == 21
    assert np.allclose(ee[".position"][-1][1], p[-1], atol=1e-9)


def test_bad_logs_raise_value_error(log, tmp_path):
    no_q = {k: v for k, v in log.items() if k != "q"}
    with pytest.raises(ValueError, match="'q'"):
        write_replay_html(no_q, tmp_path / "x.html")
    with pytest.raises(ValueError, match="unknown robot"):
        write_replay_html({**log, "robot": "kuka"}, tmp_path / "x.html")
    with pytest.raises(ValueError, match="columns"):
        write_replay_html({**log, "q": log["q"][:, :3]}, tmp_path / "x.html")
    with pytest.raises(ValueError, match="fps"):
        write_replay_html(log, tmp_path / "x.html", fps=0)


def test_check_self_contained_finds_external_fetches():
    html = """<html><head>
      <script src="https://cdn.example.com/three.js"></script>
      <link rel="stylesheet" href='//fonts.example.org/a.css'>
      <style>@import url("https://css.example.com/b.css"); body{background:url(http://x.example/bg.png)}</style>
      </head><body><img src=https://img.example/i.png>
      <script type="module">import * as M from "https://esm.example/m.js"; import("https://esm.example/n.js");
      fetch('https://api.example/data');</script>
      <!-- see https://meshcat.example/docs for the licence -->
      <script>var ns = "http://www.w3.org/2000/svg"; var u = "data:text/plain,hi";</script>
      </body></html>"""
    assert check_self_contained(html) == [
        "https://cdn.example.com/three.js",
        "//fonts.example.org/a.css",
        "https://css.example.com/b.css",
        "http://x.example/bg.png",
        "https://img.example/i.png",
        "https://esm.example/m.js",
        "https://esm.example/n.js",
        "https://api.example/data",
    ]
    assert check_self_contained("<script>let x = 1;</script>") == []


# --- the page in a browser -------------------------------------------------------

_FIND_VIEWER = """() => typeof viewer !== 'undefined' && viewer.scene_tree !== undefined
    && viewer.animator !== undefined && viewer.animator.actions.length > 0"""

# The exported page declares `var viewer = new MeshCat.Viewer(...)` at top level, so
# it is window.viewer: viewer.scene is the three.js scene, viewer.scene_tree the
# meshcat path tree (find([...]) → node, node.object the THREE.Object3D), and
# viewer.animator holds the THREE.AnimationMixer actions of the recording, with
# pause() and seek(seconds).
_PROBE = """([links, times, arrow]) => {
    const THREE = MeshCat.THREE;
    const animator = viewer.animator;
    animator.pause();
    const node = (name) => viewer.scene_tree.find(["drake", "visualizer", "puma560", name]);
    const found = links.filter((name) => viewer.scene.getObjectByName(name) !== undefined
        && node(name).object.children.length > 0);
    const base = node("base").object;
    const link6 = node("link6").object;
    const arrowObject = viewer.scene_tree.find(arrow).object;
    const samples = times.map((t) => {
        animator.seek(t);
        viewer.scene.updateMatrixWorld(true);
        // Pose of link6 relative to the (world-welded) base = X_WE in Drake's world.
        const X = new THREE.Matrix4().copy(base.matrixWorld).invert().multiply(link6.matrixWorld);
        return {p: [X.elements[12], X.elements[13], X.elements[14]],
                world: Array.from(link6.matrixWorld.elements), visible: arrowObject.visible};
    });
    return {found, samples, duration: animator.duration, loop: animator.actions[0].loop};
}"""


def _launch(playwright):
    return playwright.chromium.launch(
        executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS
    )


@pytest.mark.browser
def test_replay_renders_in_headless_chromium(replay, log, tmp_path):
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is not installed")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    path, _ = replay
    times = [0.0, 24 / FPS, 40 / FPS]  # frame times, where no interpolation happens
    active_at = [
        bool(log["active"][np.searchsorted(log["t"], t, side="right") - 1, 2]) for t in times
    ]
    assert active_at == [False, True, False]  # the wrist arrow shows only mid-way
    with sync_api.sync_playwright() as playwright:
        browser = _launch(playwright)
        try:
            page = browser.new_page(viewport={"width": 1000, "height": 750})
            errors = []
            page.on("pageerror", lambda error: errors.append(str(error)))
            page.goto(path.resolve().as_uri())
            page.wait_for_function(_FIND_VIEWER, timeout=60_000)
            result = page.evaluate(
                _PROBE, [PUMA_LINKS, times, ["replay", "singular_directions", "wrist", "rotation"]]
            )
            assert errors == []
            assert result["found"] == PUMA_LINKS
            assert result["duration"] == pytest.approx(log["t"][-1] - log["t"][0], abs=1 / FPS)
            assert result["loop"] == 2201  # THREE.LoopRepeat
            # link6 moves, and to where the log says the wrist centre is.
            first, _, last = result["samples"]
            assert np.linalg.norm(np.subtract(first["world"], last["world"])) > 0.05
            for sample, t in zip(result["samples"], times, strict=True):
                p_log = [np.interp(t, log["t"], log["p_WE"][:, i]) for i in range(3)]
                assert np.linalg.norm(np.subtract(sample["p"], p_log)) < 1e-3
            assert [s["visible"] for s in result["samples"]] == active_at

            # Rendered pixels: the frame with everything, minus the frame with our
            # objects hidden (the background is a gradient, not one colour).
            page.evaluate("() => { viewer.animator.seek(%r); viewer.render(); }" % times[1])
            full = tmp_path / "replay.png"
            page.screenshot(path=str(full))
            page.evaluate("""() => {
                viewer.scene_tree.find(["drake"]).object.visible = false;
                viewer.scene_tree.find(["replay"]).object.visible = false;
                viewer.render(); }""")
            empty = tmp_path / "background.png"
            page.screenshot(path=str(empty))
        finally:
            browser.close()

    import matplotlib.image

    image = matplotlib.image.imread(full)[..., :3]
    background = matplotlib.image.imread(empty)[..., :3]
    assert image.shape == (750, 1000, 3)
    drawn = np.abs(image - background).max(axis=2) > 0.08
    fraction = drawn.mean()
    assert fraction > 0.01, f"only {fraction:.2%} of the pixels show the robot"
    # The robot is framed: its pixels are not cut at the image border.
    rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
    assert rows[0] > 0 and rows[-1] < image.shape[0] - 1
    assert cols[0] > 0 and cols[-1] < image.shape[1] - 1
