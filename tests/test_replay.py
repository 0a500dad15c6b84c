"""The meshcat replay, rendered by a real headless Chromium (no mocks).

Chromium must be installed (``scripts/test.sh`` installs Debian's ``chromium``); without it these tests fail.
"""

from __future__ import annotations

import _thread
import base64
import io
import itertools
import json
import os
import re
import shutil
import socket
import sys
import threading
from pathlib import Path

import meshcat
import numpy as np
import pytest
import umsgpack
from conftest import ERD_ROBOTS, PLANAR_2R, REPO
from PIL import Image

from abc_traj.model.robot import PlanarArm
from abc_traj.motion.obstacles import obstacles_from
from abc_traj.replay import (
    LOCALHOST,
    Motion,
    SceneRecorder,
    alerts,
    build_motions_scene,
    build_scene,
    default_speed,
    serve_replay,
    serve_until_interrupted,
    write_motions_html,
    write_replay_html,
)
from abc_traj.replay.alerts import LinkStates
from abc_traj.replay.arm import _rgb_int
from abc_traj.replay.scene import ALERT_RGB, MOTION_RGB, emptiest_corner

DOUBLE_PENDULUM = ERD_ROBOTS / "double_pendulum_description" / "urdf" / "double_pendulum.urdf"
VIEWPORT = {"width": 800, "height": 600}
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--use-angle=swiftshader",  # software WebGL
    "--enable-unsafe-swiftshader",
]
LOCAL_SCHEMES = ("file:", "data:", "blob:")


# ------------------------------------------------------------------------------- helpers
def chromium_executable() -> str:
    for name in ("chromium", "chromium-browser"):
        found = shutil.which(name)
        if found:
            return found
    pytest.fail(
        "Chromium is needed to test the browser replay but was not found on PATH "
        "(install it, e.g. `apt-get install chromium`)",
        pytrace=False,
    )


def motion_2r(samples: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """Joint 1 from −π/2 (hanging down) to 0 (pointing along +x) in 2 s; joint 2 at 0."""
    t = np.linspace(0.0, 2.0, samples)
    s = t / t[-1]
    q1 = -np.pi / 2 + (np.pi / 2) * (3 * s**2 - 2 * s**3)
    return t, np.column_stack([q1, np.zeros_like(t)])


def hsv(image: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hue (deg), saturation and value of an (H, W, 3) uint8 RGB image."""
    rgb = image[..., :3].astype(float) / 255.0
    top, bottom = rgb.max(axis=-1), rgb.min(axis=-1)
    span = top - bottom
    safe = np.where(span > 0, span, 1.0)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    hue = np.where(
        top == r, ((g - b) / safe) % 6, np.where(top == g, (b - r) / safe + 2, (r - g) / safe + 4)
    )
    hue = np.where(span > 0, 60.0 * hue, 0.0)
    saturation = np.where(top > 0, span / np.where(top > 0, top, 1.0), 0.0)
    return hue, saturation, top


def colour_mask(image: np.ndarray, hue_lo: float, hue_hi: float) -> np.ndarray:
    """Pixels of a saturated colour whose hue lies in [hue_lo, hue_hi] degrees (any shading)."""
    hue, sat, val = hsv(image)
    return (hue >= hue_lo) & (hue <= hue_hi) & (sat > 0.5) & (val > 0.25)


def orange(image):  # link1: rgba 0.90 0.45 0.10 → hue 26°
    return colour_mask(image, 15, 40)


def blue(image):  # link2: rgba 0.15 0.45 0.85 → hue 214°
    return colour_mask(image, 200, 228)


def yellow(image):  # double pendulum base: rgba 0.96 1 0 → hue 58°
    return colour_mask(image, 48, 70)


def screenshot(page) -> np.ndarray:
    return np.array(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))


def wait_until_rendered(page) -> None:
    """Wait until the viewer has its animation and has drawn a couple of frames."""
    page.wait_for_function(
        "() => window.viewer && viewer.animator && viewer.animator.actions.length > 0",
        timeout=15000,
    )
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def is_error(message) -> bool:
    """A console error, other than the browser's own probe for a favicon on a live server."""
    where = (message.location or {}).get("url", "")
    return message.type == "error" and not where.endswith("/favicon.ico")


def page_commands(text: str) -> list[dict]:
    """The scene commands embedded in a replay page (base64 msgpack strings), decoded."""
    payloads = re.findall(r'"([A-Za-z0-9+/]{40,}={0,2})"', text)
    return [umsgpack.unpackb(base64.b64decode(p)) for p in payloads]


def open_page(browser, url: str):
    """A new page on ``url`` with every request, page error and console error recorded."""
    page = browser.new_page(viewport=VIEWPORT)
    page.requests, page.errors = [], []
    page.on("request", lambda request: page.requests.append(request.url))
    page.on("pageerror", lambda error: page.errors.append(str(error)))
    page.on("console", lambda m: page.errors.append(m.text) if is_error(m) else None)
    page.goto(url)
    wait_until_rendered(page)
    return page


def recorded_commands(arm, times, q, **options) -> tuple[list[bytes], list[dict]]:
    recorder = SceneRecorder()
    build_scene(meshcat.Visualizer(window=recorder), arm, times, q, **options)
    packed = recorder.commands()
    return packed, [umsgpack.unpackb(c) for c in packed]


def recorded_commands_of(motions) -> tuple[list[bytes], list[dict]]:
    recorder = SceneRecorder()
    build_motions_scene(meshcat.Visualizer(window=recorder), motions)
    packed = recorder.commands()
    return packed, [umsgpack.unpackb(c) for c in packed]


def machine_paths(*extra: Path) -> list[str]:
    """Absolute paths of this machine that must not leak into a page."""
    paths = {str(REPO), str(REPO.resolve()), sys.prefix, str(Path(meshcat.__file__).parent)}
    paths.update(str(p) for p in extra)
    home = str(Path.home())
    if home not in ("/", ""):
        paths.add(home)
    return sorted(p for p in paths if len(p) > 1)


def listening_addresses(port: int) -> list[str]:
    """Local addresses with a listening TCP socket on ``port`` (from /proc on Linux, else [])."""
    found = []
    for table, width in (("/proc/net/tcp", 8), ("/proc/net/tcp6", 32)):
        if not os.path.exists(table):
            continue
        with open(table) as handle:
            next(handle)
            for line in handle:
                fields = line.split()
                address, port_hex = fields[1].split(":")
                if fields[3] != "0A" or int(port_hex, 16) != port:  # 0A = LISTEN
                    continue
                raw = bytes.fromhex(address)
                if width == 8:
                    found.append(socket.inet_ntop(socket.AF_INET, raw[::-1]))
                else:  # four little-endian 32-bit words
                    words = b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4))
                    found.append(socket.inet_ntop(socket.AF_INET6, words))
    return found


def can_connect(host: str, port: int) -> bool:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    try:
        with socket.socket(family, socket.SOCK_STREAM) as sock:
            sock.settimeout(1.0)
            sock.connect((host, port))
        return True
    except OSError:
        return False


def port_of(url: str) -> int:
    return int(re.match(r"^\w+://[^:/]+:(\d+)", url).group(1))


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def browser():
    executable = chromium_executable()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=executable, args=CHROMIUM_ARGS)
        yield launched
        launched.close()


@pytest.fixture(scope="module")
def replay_page(tmp_path_factory, arm2):
    times, q = motion_2r()
    path = tmp_path_factory.mktemp("replay") / "replay.html"
    written = write_replay_html(
        path,
        arm2,
        times,
        q,
        obstacles=[(0.30, -0.30, 0.05)],
        start=arm2.tip_position(q[0]),
        goal=arm2.tip_position(q[-1]),
    )
    return written


# --------------------------------------------------------------------------- static page
def test_replay_page_renders_the_arm_and_plays_offline(browser, replay_page):
    page = open_page(browser, replay_page.as_uri())
    try:
        first = screenshot(page)
        page.wait_for_timeout(700)
        second = screenshot(page)
        (replay_page.parent / "replay.png").write_bytes(page.screenshot())
    finally:
        page.close()
    assert page.errors == []
    for shot in (first, second):
        assert orange(shot).sum() > 400, "link 1 (orange) is not on screen"
        assert blue(shot).sum() > 400, "link 2 (blue) is not on screen"
    changed = np.any(np.abs(first.astype(int) - second.astype(int)) > 30, axis=-1)
    assert changed.mean() > 0.002, "the animation did not advance"
    ys1, xs1 = np.nonzero(orange(first))
    ys2, xs2 = np.nonzero(orange(second))
    assert np.hypot(xs1.mean() - xs2.mean(), ys1.mean() - ys2.mean()) > 3, "link 1 did not move"
    foreign = [u for u in page.requests if not u.startswith(LOCAL_SCHEMES)]
    assert foreign == [], f"the page made network requests: {foreign}"


def test_replay_page_is_self_contained(replay_page, tmp_path_factory):
    text = replay_page.read_text(encoding="utf-8")
    assert not re.search(r"<script[^>]*\bsrc\s*=", text, re.I), "the page loads an external script"
    assert not re.search(r"""\b(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", text, re.I)
    payloads = re.findall(r'"([A-Za-z0-9+/]{40,}={0,2})"', text)
    assert payloads, "no embedded scene commands"
    decoded = b"".join(base64.b64decode(p) for p in payloads)
    for path in machine_paths(replay_page.parent, tmp_path_factory.getbasetemp()):
        assert path not in text, f"the page contains the machine path {path}"
        assert path.encode() not in decoded, f"a scene command contains the machine path {path}"
    last = umsgpack.unpackb(base64.b64decode(payloads[-1]))
    assert last["type"] == "set_animation" and last["options"]["play"] is True
    assert last["options"]["repetitions"] == float("inf")  # loops forever


def test_scene_holds_geometry_markers_path_and_animation(arm2):
    times, q = motion_2r()
    _, commands = recorded_commands(
        arm2, times, q, obstacles=[(0.30, -0.30, 0.05), (-0.2, -0.4, 0.03)], start=(0.0, -0.6096),
        goal=(0.6096, 0.0), fps=30, hold_s=0.5,
    )
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    visuals = [p for p in objects if "/robot/visuals/" in p]
    assert sorted(p.rsplit("/", 1)[1] for p in visuals) == ["base_link_0", "link1_0", "link2_0"]
    colours = {p.rsplit("/", 1)[1]: objects[p]["materials"][0]["color"] for p in visuals}
    assert colours["link1_0"] == (229 << 16) + (114 << 8) + 25  # URDF rgba 0.90 0.45 0.10
    assert colours["link2_0"] == (38 << 16) + (114 << 8) + 216  # URDF rgba 0.15 0.45 0.85
    assert sum("/obstacles/" in p for p in objects) == 2
    for marker in ("start", "goal", "tip_path"):
        assert f"/meshcat/abc_traj/{marker}" in objects
    assert objects["/meshcat/abc_traj/tip_path"]["object"]["type"] == "Line"

    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    assert commands[-1] is animation
    clips = {a["path"]: a["clip"] for a in animation["animations"]}
    assert set(clips) == set(visuals)
    clip = clips["/meshcat/abc_traj/robot/visuals/link2_0"]
    assert clip["fps"] == 30
    tracks = {t["name"]: t["keys"] for t in clip["tracks"]}
    assert set(tracks) == {".position", ".quaternion", ".scale"}
    times_in_frames = [k["time"] for k in tracks[".position"]]
    # 2 s at 30 fps = frames 0..60, plus a 0.5 s (15-frame) hold at each end
    assert times_in_frames[0] == 0 and times_in_frames[1] == 15 and times_in_frames[-1] == 90
    assert len(times_in_frames) == 61 + 2
    # link 2's cylinder is centred between elbow and tip, first below the shoulder, then right of it
    for key, pose in ((tracks[".position"][1], q[0]), (tracks[".position"][-1], q[-1])):
        middle = arm2.plane.to_world(arm2.chain_points(pose)[1:].mean(axis=0))
        np.testing.assert_allclose(key["value"], middle, atol=1e-9)


def test_building_twice_replaces_the_scene(arm2):
    times, q = motion_2r()
    recorder = SceneRecorder()
    visualizer = meshcat.Visualizer(window=recorder)
    build_scene(visualizer, arm2, times, q, obstacles=[(0.3, -0.3, 0.05)])
    first = len(recorder.commands())
    build_scene(visualizer, arm2, times, q)
    second = recorder.commands()
    assert len(second) == first - 2  # the obstacle (object, transform) is gone; nothing doubled
    assert not any(b"/obstacles/" in c for c in second)


def test_bad_motion_is_refused_and_leaves_no_file(tmp_path, arm2):
    times, q = motion_2r()
    target = tmp_path / "replay.html"
    target.write_text("previous page")
    with pytest.raises(ValueError, match="shape"):
        write_replay_html(target, arm2, times, q[:, :1])
    with pytest.raises(ValueError, match="increasing"):
        write_replay_html(target, arm2, times[::-1], q)
    assert target.read_text() == "previous page"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["replay.html"]
    written = write_replay_html(tmp_path / "new" / "replay.html", arm2, times, q)
    assert written.is_file() and sorted(p.name for p in written.parent.iterdir()) == ["replay.html"]


def test_double_pendulum_scene_embeds_its_stl_meshes(browser, tmp_path):
    arm = PlanarArm(DOUBLE_PENDULUM)
    times = np.linspace(0.0, 1.5, 40)
    q = np.column_stack([np.linspace(0.0, 1.2, 40), np.linspace(0.0, -0.8, 40)])
    path = write_replay_html(tmp_path / "double_pendulum.html", arm, times, q)
    meshes = {
        c["path"].rsplit("/", 1)[1]: c["object"]["geometries"][0]
        for c in page_commands(path.read_text(encoding="utf-8"))
        if c["type"] == "set_object" and "/robot/visuals/" in c["path"]
    }
    assert sorted(meshes) == ["base_link_0", "link1_0", "link2_0"]
    for name, geometry in meshes.items():  # each STL file is in the page, byte for byte
        assert geometry["format"] == "stl"
        stl = DOUBLE_PENDULUM.parents[1] / "meshes" / f"{name[:-2]}.stl"
        assert geometry["data"].data == stl.read_bytes()
    page = open_page(browser, path.as_uri())
    try:
        shot = screenshot(page)
    finally:
        page.close()
    assert page.errors == []
    assert yellow(shot).sum() > 200, "the (yellow) base mesh is not on screen"


def test_links_without_visuals_are_drawn_as_cylinders(tmp_path):
    text = PLANAR_2R.read_text()
    bare = tmp_path / "bare_2r.urdf"
    bare.write_text(re.sub(r"<visual>.*?</visual>", "", text, flags=re.S))
    arm = PlanarArm(bare)
    times, q = motion_2r(10)
    recorder = SceneRecorder()
    scene = build_scene(meshcat.Visualizer(window=recorder), arm, times, q)
    assert scene.skeleton
    assert scene.node_paths == [f"/meshcat/abc_traj/robot/skeleton/link{k}" for k in (1, 2)]
    cylinders = [
        umsgpack.unpackb(c)["object"]["geometries"][0]
        for c in recorder.commands()
        if b"/robot/skeleton/" in c and umsgpack.unpackb(c)["type"] == "set_object"
    ]
    assert [g["height"] for g in cylinders] == pytest.approx([0.3048, 0.3048])


# ---------------------------------------------------------------------------- live server
def test_served_replay_listens_on_localhost_only_and_stops(browser, arm2):
    times, q = motion_2r()
    server = serve_replay(arm2, times, q, obstacles=[(0.30, -0.30, 0.05)], panel=["f 9.87"])
    try:
        assert server.url.startswith(f"http://{LOCALHOST}:")
        assert server.zmq_url.startswith(f"tcp://{LOCALHOST}:")
        ports = [port_of(server.url), port_of(server.zmq_url)]
        for port in ports:
            addresses = listening_addresses(port)
            assert all(a == LOCALHOST for a in addresses), f"port {port} listens on {addresses}"
            assert can_connect(LOCALHOST, port)
            assert not can_connect("127.0.0.2", port), f"port {port} is not bound to 127.0.0.1 only"
            assert not can_connect("::1", port)
        page = open_page(browser, server.url)
        try:
            shot = screenshot(page)
            page.click("#replay-play")  # the live page has the same controls as the one on disk
            page.fill("#replay-slider", "1.25")
            live_time = motion_time(page)
            live_panel = page.inner_text("#replay-panel")
        finally:
            page.close()
        assert page.errors == []
        assert orange(shot).sum() > 400 and blue(shot).sum() > 400
        assert live_time == pytest.approx(1.25, abs=1e-3)
        assert "f 9.87" in live_panel
        origin = server.url.split("/static/")[0]
        foreign = [u for u in page.requests if not u.startswith((origin,) + LOCAL_SCHEMES)]
        assert foreign == [], f"the live page made requests elsewhere: {foreign}"
    finally:
        server.close()
    assert server.closed
    assert server.process.poll() is not None, "the server process is still running"
    with pytest.raises(ProcessLookupError):
        os.kill(server.process.pid, 0)
    assert not any(can_connect(LOCALHOST, port) for port in ports)
    server.close()  # idempotent


def test_serve_until_interrupted_closes_on_ctrl_c(arm2, default_signals):  # interrupt_main needs the handler
    times, q = motion_2r(20)

    class Console(io.StringIO):
        """Presses Ctrl-C shortly after the URL has been printed."""

        def write(self, text):
            if "http://" in text:
                threading.Timer(0.3, _thread.interrupt_main).start()
            return super().write(text)

    console = Console()
    server = serve_until_interrupted(arm2, times, q, stream=console, poll_s=0.05)
    assert f"Replay served at {server.url}" in console.getvalue()
    assert server.url.startswith(f"http://{LOCALHOST}:")
    assert server.closed and server.process.poll() is not None
    assert not can_connect(LOCALHOST, port_of(server.url))


def test_context_manager_stops_the_server(arm2):
    times, q = motion_2r(10)
    with serve_replay(arm2, times, q) as server:
        assert server.process.poll() is None
        assert can_connect(LOCALHOST, port_of(server.url))
    assert server.process.poll() is not None


def test_the_live_server_takes_free_ports_from_the_system(arm2):
    """Both ports come from the kernel's ephemeral range (port 0), not from meshcat's fixed 6000
    and 7000 upwards: another program, or another copy of these tests, taking a port then cannot
    break the server or a check that the port is closed afterwards."""
    low, high = map(int, Path("/proc/sys/net/ipv4/ip_local_port_range").read_text().split())
    times, q = motion_2r(10)
    with serve_replay(arm2, times, q) as server:
        ports = [port_of(server.url), port_of(server.zmq_url)]
        assert all(low <= port <= high for port in ports), ports
        assert can_connect(LOCALHOST, ports[0])


# ------------------------------------------------------------------------ on-page controls
def screen_point(scene, point, viewport=VIEWPORT) -> np.ndarray:
    """Pixel (x, y) where a plane point (m) appears: the camera looks at the plane face-on."""
    focal = (viewport["height"] / 2) / np.tan(np.radians(30.0) / 2)
    dx, dy = (np.asarray(point) - scene.view_center_plane) * focal / scene.camera_distance_m
    return np.array([viewport["width"] / 2 + dx, viewport["height"] / 2 - dy])


def lies_along(mask: np.ndarray, a: np.ndarray, b: np.ndarray, width_px: float = 12.0) -> tuple[float, float]:
    """For the pixels of ``mask``: the share within ``width_px`` of the segment a–b (pixels), and
    the share of the segment's length they cover."""
    ys, xs = np.nonzero(mask)
    points = np.column_stack([xs, ys]).astype(float)
    direction = b - a
    s = np.clip((points - a) @ direction / (direction @ direction), 0.0, 1.0)
    near = np.linalg.norm(points - (a + s[:, None] * direction), axis=1) < width_px
    covered = np.unique(np.minimum(np.floor(s[near] * 20), 19)).size / 20 if near.any() else 0.0
    return float(near.mean()), float(covered)


def near_chain(mask: np.ndarray, chain_px: list[np.ndarray], width_px: float = 12.0) -> float:
    """Share of the pixels of ``mask`` within ``width_px`` of any link of a chain (pixels)."""
    ys, xs = np.nonzero(mask)
    points = np.column_stack([xs, ys]).astype(float)
    distance = np.full(len(points), np.inf)
    for a, b in itertools.pairwise(chain_px):
        s = np.clip((points - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        distance = np.minimum(distance, np.linalg.norm(points - (a + s[:, None] * (b - a)), axis=1))
    return float((distance < width_px).mean())


def motion_time(page) -> float:
    text = page.inner_text("#replay-time")
    match = re.match(r"t = ([\d.]+) s / ([\d.]+) s", text)
    assert match, text
    return float(match.group(1))


def test_default_speed_slows_short_motions_only():
    assert default_speed(0.2) == pytest.approx(0.1)  # the free 2R optimum lasts 2 s on screen
    assert default_speed(0.05) == pytest.approx(0.1)  # never below the slowest speed offered
    assert default_speed(0.89) == pytest.approx(0.4)
    assert default_speed(2.0) == 1.0 and default_speed(7.0) == 1.0


def test_controls_pause_at_a_set_time_and_show_the_arm_there(browser, tmp_path, arm2):
    times, q = motion_2r()
    options = dict(obstacles=[(0.30, -0.30, 0.05)], start=arm2.tip_position(q[0]), goal=arm2.tip_position(q[-1]))
    path = write_replay_html(tmp_path / "replay.html", arm2, times, q, panel=["f 1.234", "feasible yes"], **options)
    scene = build_scene(meshcat.Visualizer(window=SceneRecorder()), arm2, times, q, **options)
    page = open_page(browser, path.as_uri())
    try:
        assert page.inner_text("#replay-play") == "Pause"  # plays on opening
        page.click("#replay-play")
        assert page.inner_text("#replay-play") == "Play"
        assert page.evaluate("viewer.animator.playing") is False
        for t_set in (0.5, 1.5):
            page.fill("#replay-slider", str(t_set))
            assert motion_time(page) == pytest.approx(t_set, abs=1e-3)
            page.evaluate("() => new Promise(r => setTimeout(r, 300))")  # paused: time stays put
            page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
            assert motion_time(page) == pytest.approx(t_set, abs=1e-3)
            shot = screenshot(page)
            pose = np.array([np.interp(t_set, times, q[:, j]) for j in range(2)])
            chain = arm2.chain_points(pose)
            for mask, (a, b) in ((orange(shot), chain[:2]), (blue(shot), chain[1:])):
                assert mask.sum() > 300, f"a link is not on screen at t = {t_set} s"
                near, covered = lies_along(mask, screen_point(scene, a), screen_point(scene, b))
                assert near > 0.95 and covered > 0.6, f"a link is not where q({t_set} s) puts it"
        assert "f 1.234" in page.inner_text("#replay-panel") and "feasible yes" in page.inner_text("#replay-panel")
        box = page.locator("#replay-panel").bounding_box()
    finally:
        page.close()
    assert page.errors == []
    # A quarter turn from hanging down to pointing along +x sweeps a quarter disc: the view's
    # bottom-right corner, outside it, is the one empty corner, and the numbers go there.
    assert scene.panel_corner == "bottom-right"
    assert box["x"] > VIEWPORT["width"] / 2 and box["y"] > VIEWPORT["height"] / 2
    sweep = [screen_point(scene, p) for pose in q for p in arm2.chain_points(pose)]
    inside = [(box["x"] <= x <= box["x"] + box["width"]) and (box["y"] <= y <= box["y"] + box["height"])
              for x, y in sweep]
    assert not any(inside), "the numbers panel covers a joint of the motion"


def test_the_panel_goes_to_the_emptiest_corner():
    top_right_empty = np.array([[-0.9, 0.9], [-0.8, -0.7], [0.9, -0.9], [0.6, 0.4]])  # (0.6, 0.4): not far enough up
    assert emptiest_corner(top_right_empty) == "top-right"
    assert emptiest_corner(np.zeros((3, 2))) == "top-left"  # a tie: the first
    crowded = np.array([[-0.9, 0.9], [-0.7, 0.8], [0.7, 0.7], [0.7, -0.7], [-0.7, -0.7]])
    assert emptiest_corner(crowded) == "top-right"  # one point each but top-left's two: the first of the rest


def test_controls_change_the_speed_and_play_on(browser, replay_page):
    page = open_page(browser, replay_page.as_uri())
    try:
        assert page.input_value("#replay-speed") == "1"  # a 2 s motion plays in real time by default
        page.fill("#replay-speed", "0.5")
        assert page.inner_text("#replay-speed-value") == "0.5×"
        assert page.evaluate("viewer.animator.mixer.timeScale") == pytest.approx(0.5)
        page.click("#replay-play")  # pause
        page.fill("#replay-slider", "0.1")
        page.click("#replay-play")  # play on from t = 0.1 s
        # motion time gained per time of the page's clock, over about a second of playing
        rate = page.evaluate("""() => new Promise(resolve => {
            const t0 = performance.now(), a0 = viewer.animator.actions[0].time;
            setTimeout(() => requestAnimationFrame(() => resolve(
                (viewer.animator.actions[0].time - a0) / ((performance.now() - t0) / 1000))), 1000);
        })""")
        assert 0.25 < rate < 0.75, f"motion time advanced {rate:.2f}× the page's clock at speed 0.5×"
        assert motion_time(page) > 0.1
    finally:
        page.close()
    assert page.errors == []


def test_a_short_motion_plays_slowed_by_default(browser, tmp_path, arm2):
    times = np.linspace(0.0, 0.2, 21)
    q = np.column_stack([np.linspace(-np.pi / 2, 0.0, 21), np.zeros(21)])
    path = write_replay_html(tmp_path / "short.html", arm2, times, q)
    page = open_page(browser, path.as_uri())
    try:
        assert float(page.input_value("#replay-speed")) == pytest.approx(0.1)
        assert page.evaluate("viewer.animator.mixer.timeScale") == pytest.approx(0.1)
        note = page.inner_text("#replay-speed-note")
        assert "0.1×" in note and "0.20 s motion lasts 2.0 s" in note
        assert page.inner_text("#replay-time").endswith("/ 0.200 s")
    finally:
        page.close()
    assert page.errors == []


def test_several_motions_play_together_in_their_colours(browser, tmp_path, arm2, arm3):
    times, q = motion_2r()
    t3 = np.linspace(0.0, 1.0, 30)
    q3 = np.column_stack([np.linspace(-np.pi / 2, 0.3, 30), np.linspace(0.0, 0.4, 30), np.zeros(30)])
    motions = [Motion(arm2, times, q, label="two links", panel=("f 1",)),
               Motion(arm3, t3, q3, label="three links", panel=("f 2",), obstacles=((0.3, -0.3, 0.05),))]
    scene = build_motions_scene(meshcat.Visualizer(window=SceneRecorder()), motions)
    assert scene.motion_duration_s == pytest.approx(2.0)  # the longer motion sets the time axis
    path = write_motions_html(tmp_path / "compare.html", motions)
    page = open_page(browser, path.as_uri())
    try:
        page.click("#replay-play")
        page.fill("#replay-slider", "1.5")  # the shorter motion rests on its last pose by now
        page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        shot = screenshot(page)
        box = page.locator("#replay-panel").bounding_box()
        shot[int(box["y"]) : int(box["y"] + box["height"]) + 1,
             int(box["x"]) : int(box["x"] + box["width"]) + 1] = 255  # not the legend's swatches
        legend = page.inner_text("#replay-panel")
        swatches = page.eval_on_selector_all(".replay-swatch",
                                             "els => els.map(e => getComputedStyle(e).backgroundColor)")
    finally:
        page.close()
    assert page.errors == []
    assert "two links" in legend and "three links" in legend
    assert len(set(swatches)) == 2
    magenta = colour_mask(shot, 315, 335)  # MOTION_RGB[0]: 0.85 0.15 0.55
    sky = colour_mask(shot, 196, 210)  # MOTION_RGB[1]: 0.10 0.55 0.85
    assert magenta.sum() > 300 and sky.sum() > 300
    rest = [screen_point(scene, p) for p in arm3.chain_points(q3[-1])]  # the 3-link arm's last pose
    # pixels whose neighbours 3 px away are sky-blue too: the arm, not the thin tip path
    thick = sky & np.roll(sky, 3, 0) & np.roll(sky, -3, 0) & np.roll(sky, 3, 1) & np.roll(sky, -3, 1)
    assert thick.sum() > 200 and near_chain(thick, rest) > 0.95, \
        "the second (sky-blue) arm is not resting on its last pose"


def test_replay_of_a_saved_result_in_the_first_format(browser, tmp_path):
    """`abc-traj replay` on a result.json of version 0.1.0: the arm is where the file's q(t) puts it."""
    from abc_traj.cli import replay_main
    from abc_traj.io.saved import load_result

    first_format = REPO / "tests" / "data" / "result_format_0_1_0.json"
    assert replay_main([str(first_format), "--no-serve", "--out", str(tmp_path)]) == 0
    saved = load_result(first_format)
    motion = Motion(saved.arm, saved.t_s, saved.q_rad, obstacles=saved.obstacles, start=saved.start,
                    goal=saved.goal, tip_path=saved.chain_m[:, -1])
    scene = build_motions_scene(meshcat.Visualizer(window=SceneRecorder()), [motion])
    page = open_page(browser, (tmp_path / "replay.html").as_uri())
    try:
        page.click("#replay-play")
        page.fill("#replay-slider", "2.0")
        page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        assert motion_time(page) == pytest.approx(2.0, abs=1e-3)
        page.click("#replay-panel summary")  # fold the numbers away to see the whole arm
        shot = screenshot(page)
        page.click("#replay-panel summary")
        panel = page.inner_text("#replay-panel")
    finally:
        page.close()
    assert page.errors == []
    assert "feasible NO (dense check)" in panel and "min clearance -47.48 mm" in panel
    pose = np.array([np.interp(2.0, saved.t_s, saved.q_rad[:, j]) for j in range(2)])
    chain = saved.arm.chain_points(pose)
    for mask, (a, b) in ((orange(shot), chain[:2]), (blue(shot), chain[1:])):
        assert mask.sum() > 300
        near, covered = lies_along(mask, screen_point(scene, a), screen_point(scene, b))
        assert near > 0.95 and covered > 0.6, "the arm is not where the saved q(2 s) puts it"


def test_the_page_of_a_retimed_result_shows_the_retimed_motions_numbers(browser, tmp_path):
    """A retimed result's page: the panel gives the numbers of the motion it plays (t_T as long as
    the motion, coal's closest approach on its clock) and the planned timing's, labelled."""
    from abc_traj.cli import replay_main

    document = json.loads((REPO / "tests" / "data" / "result_format_0_1_0.json").read_text())
    samples = document["samples"]
    duration = samples["t"][-1] / 10
    document["retimed_samples"] = {**samples, "t": [t / 10 for t in samples["t"]]}
    document["time_optimal"] = {"duration_s": duration, "applied": True, "feasible": True}
    document["retimed_fitness"] = {
        "f": 8.25, "f_f": 8.25, "f_ob": 1.0, "t_T": duration, "min_clearance": 0.00952, "peak_torque": [44.96, 19.96],
        "feasible": True, "exact_clearance": {"clearance_m": 0.0149, "link": "link2", "obstacle": 0, "time_s": 0.04115},
    }
    path = tmp_path / "result.json"
    path.write_text(json.dumps(document))
    assert replay_main([str(path), "--no-serve", "--out", str(tmp_path / "page")]) == 0
    page = open_page(browser, (tmp_path / "page" / "replay.html").as_uri())
    try:
        panel = page.inner_text("#replay-panel")
        motion_s = page.evaluate("() => JSON.parse(document.getElementById('replay-config').textContent).motion_s")
    finally:
        page.close()
    assert page.errors == []
    assert motion_s == pytest.approx(duration)
    assert f"t_T {duration:.4g} s" in panel and "coal 14.90 mm: link2 to obstacle 1 at t = 0.04115 s" in panel
    assert "peak torque shoulder 45/45, elbow 20/20 N·m" in panel
    planned = document["fitness"]
    assert f"planned timing: f {planned['f']:.4g}, t_T {planned['t_T']:.4g} s, feasible NO\n" in panel
    assert "\n  min clearance -47.48 mm" in panel


def test_every_obstacle_shape_is_a_pillar_over_its_outline(arm2):
    from abc_traj.motion.obstacles import Capsule, Circle, ConvexPolygon, Rectangle

    times, q = motion_2r()
    shapes = [Circle((0.3, -0.3), 0.05), Rectangle((0.3, -0.3), 0.1, 0.04, 30.0),
              ConvexPolygon(((-0.3, 0.3), (-0.2, 0.3), (-0.25, 0.4))), Capsule((0.35, 0.3), (0.45, 0.35), 0.03)]
    _, commands = recorded_commands(arm2, times, q, obstacles=shapes)
    objects = {c["path"]: c["object"]["geometries"][0] for c in commands if c["type"] == "set_object"}
    poses = {c["path"]: np.reshape(c["matrix"], (4, 4)).T for c in commands if c["type"] == "set_transform"}
    plane = arm2.plane
    for i, shape in enumerate(shapes):
        path = f"/meshcat/abc_traj/obstacles/{i}"
        geometry = objects[path]
        if geometry["type"] == "CylinderGeometry":  # its axis is local y
            radius, height = geometry["radiusTop"], geometry["height"]
            angles = np.linspace(0, 2 * np.pi, 12)
            local = np.vstack([np.column_stack([radius * np.cos(angles), np.full(12, y), radius * np.sin(angles)])
                               for y in (-height / 2, height / 2)])
        elif geometry["type"] == "BoxGeometry":
            half = 0.5 * np.array([geometry["width"], geometry["height"], geometry["depth"]])
            local = half * np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        else:
            assert geometry["type"] == "BufferGeometry"
            local = np.frombuffer(geometry["data"]["attributes"]["position"]["array"].data, np.float32).reshape(-1, 3)
        world = local @ poses[path][:3, :3].T + poses[path][:3, 3]
        offset = world - plane.origin
        in_plane = np.column_stack([offset @ plane.x_axis, offset @ plane.y_axis])
        # every vertex stands over the shape's boundary, and the pillar spans the plane
        np.testing.assert_allclose(shape.link_gaps(np.stack([in_plane, in_plane], axis=1)), 0.0, atol=1e-6)
        along_normal = offset @ plane.normal
        assert along_normal.min() < 0 < along_normal.max()


def test_meshcats_own_panel_is_hidden_and_shown_without_its_animation_folder(browser, replay_page):
    page = open_page(browser, replay_page.as_uri())
    try:
        assert page.evaluate("getComputedStyle(viewer.gui.domElement).display") == "none"
        page.click("#replay-meshcat")
        assert page.evaluate("getComputedStyle(viewer.gui.domElement).display") == "block"
        # its animation controls count the pause before the motion and meshcat's speed: kept hidden
        assert page.evaluate("getComputedStyle(viewer.animator.folder.domElement.parentElement).display") == "none"
        page.click("#replay-meshcat")
        assert page.evaluate("getComputedStyle(viewer.gui.domElement).display") == "none"
    finally:
        page.close()
    assert page.errors == []


def test_reset_view_goes_back_to_the_pages_framing_after_a_zoom(browser, replay_page):
    page = open_page(browser, replay_page.as_uri())
    camera = "() => viewer.camera.getWorldPosition(new viewer.camera.position.constructor()).toArray()"
    try:
        page.click("#replay-play")  # paused: the screenshots compare the view, not the motion
        framed, before = page.evaluate(camera), screenshot(page)
        page.mouse.move(VIEWPORT["width"] / 2, VIEWPORT["height"] / 2)
        for _ in range(5):
            page.mouse.wheel(0, -300)  # zoom in, as a user does
        moved = f"() => {{ var p = ({camera})(), f = {json.dumps(framed)}; " \
                "return Math.hypot(p[0] - f[0], p[1] - f[1], p[2] - f[2]) > 1e-3; }"
        page.wait_for_function(moved)
        page.click("#replay-reset-view")
        np.testing.assert_allclose(page.evaluate(camera), framed, atol=1e-9)
        page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        after = screenshot(page)
    finally:
        page.close()
    assert page.errors == []
    assert abs(int(orange(after).sum()) - int(orange(before).sum())) <= 0.02 * orange(before).sum()


def test_the_png_button_saves_the_view_with_the_arm_in_it(browser, replay_page, tmp_path):
    page = open_page(browser, replay_page.as_uri())
    try:
        with page.expect_download() as download:
            page.click("#replay-png")
        assert download.value.suggested_filename == "replay.png"
        saved = tmp_path / "replay.png"
        download.value.save_as(saved)
    finally:
        page.close()
    assert page.errors == []
    assert saved.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    image = np.array(Image.open(saved).convert("RGB"))
    assert image.shape[1] == VIEWPORT["width"] and image.shape[0] <= VIEWPORT["height"]
    assert orange(image).sum() > 300 and blue(image).sum() > 300  # both links are in the picture


def _states_of_a_collision(times: np.ndarray, arm) -> tuple[LinkStates, np.ndarray]:
    """Link 2 in collision from 0.8 s to 1.2 s, worst at 1.0 s; link 1 over a limit at 1.0 s."""
    states = np.zeros((len(times), arm.n), np.int8)
    window = (times >= 0.8) & (times <= 1.2)
    states[window, 1] = alerts.COLLISION
    worst = int(np.argmin(np.abs(times - 1.0)))
    states[worst, 0] = alerts.OVER_LIMIT
    return LinkStates(states, worst, "link 2 (elbow) in collision, 4 mm deep"), window


def test_links_show_their_state_at_the_current_time_and_the_worst_instant_is_on_the_time_bar(browser, tmp_path,
                                                                                           arm2):
    times, q = motion_2r(81)
    states, window = _states_of_a_collision(times, arm2)
    path = write_replay_html(tmp_path / "replay.html", arm2, times, q, alerts=states)
    page = open_page(browser, path.as_uri())
    paths = page.evaluate("JSON.parse(document.getElementById('replay-config').textContent).alerts[0].paths")
    shown = "p => viewer.scene_tree.find(p.split('/').filter(Boolean)).object.visible"
    try:
        tick = page.locator(".replay-worst")
        assert tick.count() == 1 and "worst at t = 1.000 s, link 2 (elbow) in collision" in tick.get_attribute("title")
        slider = page.locator("#replay-slider").bounding_box()
        box = tick.bounding_box()
        assert box["x"] + box["width"] / 2 == pytest.approx(slider["x"] + slider["width"] / 2, abs=3)  # 1 s of 2 s
        tick.click()
        assert page.inner_text("#replay-play") == "Play"  # paused there
        assert motion_time(page) == pytest.approx(times[states.worst_index], abs=1e-3)
        assert page.evaluate(shown, paths[1]) and page.evaluate(shown, paths[0])
        colour = page.evaluate("p => viewer.scene_tree.find(p.split('/').filter(Boolean)).object"
                               ".children[0].material.color.toArray()", paths[1])
        np.testing.assert_allclose(colour, ALERT_RGB[alerts.COLLISION], atol=1e-6)
        overloaded = page.evaluate("p => viewer.scene_tree.find(p.split('/').filter(Boolean)).object"
                                   ".children[0].material.color.toArray()", paths[0])
        np.testing.assert_allclose(overloaded, ALERT_RGB[alerts.OVER_LIMIT], atol=1e-6)  # the shoulder's link
        page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
        shot = screenshot(page)
        red = colour_mask(shot, 0, 8) | colour_mask(shot, 352, 360)
        assert red.sum() > 200, "the colliding link is not drawn in red"
        page.fill("#replay-slider", "0.5")  # before the window: every link as it is
        assert not page.evaluate(shown, paths[1]) and not page.evaluate(shown, paths[0])
        page.fill("#replay-slider", str(times[window][-1]))
        assert page.evaluate(shown, paths[1]) and not page.evaluate(shown, paths[0])
    finally:
        page.close()
    assert page.errors == []


def test_link_states_name_the_overloaded_joint_the_colliding_link_and_the_near_one(arm2):
    times, q = motion_2r(41)
    tau = np.zeros_like(q)
    tau[10, 1] = 25.0  # the elbow over its 20 N·m limit, by 25 %
    limits = np.array([45.0, 20.0])
    found = alerts.link_states(arm2, q, tau, limits)
    assert found.states[10].tolist() == [alerts.OK, alerts.OVER_LIMIT] and found.states.sum() == alerts.OVER_LIMIT
    assert found.worst_index == 10 and found.worst == "link 2 (elbow) over a limit, 25 % past it"
    # the arm hanging straight down, still: a circle 5 mm into link 2's capsule at its middle ...
    q = np.repeat(q[:1], 5, axis=0)
    radii = np.array([0.02, 0.02])
    chain = arm2.chain_points(q[0])
    middle = (chain[1] + chain[2]) / 2
    inside = (middle[0] + 0.02 + 0.01 - 0.005, middle[1], 0.01)
    found = alerts.link_states(arm2, q, np.zeros_like(q), limits, obstacles=obstacles_from([inside]),
                               margin_m=0.01, link_radii_m=radii)
    assert found.states[0].tolist() == [alerts.OK, alerts.COLLISION] and found.worst_index == 0
    assert found.worst == "link 2 (elbow) in collision, 5 mm deep"
    # ... and one 5 mm away from it, within the 10 mm margin: near, not touching
    near = (middle[0] + 0.02 + 0.01 + 0.005, middle[1], 0.01)
    found = alerts.link_states(arm2, q, np.zeros_like(q), limits, obstacles=obstacles_from([near]), margin_m=0.01,
                               link_radii_m=radii)
    assert found.states[0].tolist() == [alerts.OK, alerts.NEAR] and found.worst == "link 2 (elbow) inside the " \
        "safety margin, 5 mm from it"
    assert alerts.link_states(arm2, q, np.zeros_like(q), limits).worst_index is None  # all well: nothing to mark


def test_a_three_plan_comparison_colours_each_plans_obstacles_and_lists_every_plan(browser, tmp_path, arm2):
    times, q = motion_2r()
    shared, own = (0.3, -0.3, 0.05), (-0.2, -0.4, 0.03)
    lines = [("f 1.5", "feasible yes (dense check)"), ("f 2.5", "feasible NO (dense check)", "  torque over ...",
                                                      "min clearance 3 mm"), ("f 3.5", "feasible yes")]
    motions = [Motion(arm2, times, q * (1 - 0.1 * i), label=f"plan {i}", panel=lines[i], start=(0.0, -0.6096),
                      goal=(0.6096, 0.0) if i < 2 else (0.5, 0.1), obstacles=(shared, own) if i == 1 else (shared,))
               for i in range(3)]
    _, commands = recorded_commands_of(motions)
    objects = {c["path"]: c["object"] for c in commands if c["type"] == "set_object"}
    colour = {p.rsplit("/", 2)[-2] + "/" + p.rsplit("/", 1)[1]: objects[p]["materials"][0]["color"] for p in objects
              if "/obstacles/" in p or p.rsplit("/", 1)[1].startswith(("start", "goal"))}
    grey = np.array([0.40, 0.42, 0.48])
    plan1_obstacle, plan2 = _rgb_int((grey + MOTION_RGB[1]) / 2), _rgb_int(MOTION_RGB[2])
    # shared by all: grey; plan 1's own: its colour, muted by the grey
    assert colour["obstacles/0"] == _rgb_int(grey) and colour["obstacles/1"] == plan1_obstacle
    assert colour["abc_traj/start"] == _rgb_int((0.20, 0.70, 0.30))  # every plan's start: the start's green
    assert colour["abc_traj/goal"] == _rgb_int(MOTION_RGB[0]) and colour["abc_traj/goal1"] == plan2  # plans 0-1's, 2's
    path = write_motions_html(tmp_path / "compare.html", motions)
    page = open_page(browser, path.as_uri())
    try:
        rows = page.locator("#replay-panel .replay-plan summary")
        assert rows.count() == 3
        texts = [rows.nth(i).inner_text() for i in range(3)]
        panel = page.locator("#replay-panel").bounding_box()
        boxes = [rows.nth(i).bounding_box() for i in range(3)]
    finally:
        page.close()
    assert page.errors == []
    assert "plan 1" in texts[1] and "f 2.5" in texts[1] and "feasible NO" in texts[1]
    assert all(panel["y"] <= b["y"] and b["y"] + b["height"] <= panel["y"] + panel["height"] + 1 for b in boxes)
    assert panel["height"] < 0.2 * VIEWPORT["height"]  # one row a plan: small, nothing of the numbers hidden


def test_plots_beside_the_view_follow_the_time_slider(browser, tmp_path, arm2):
    times, q = motion_2r(81)
    qd = np.gradient(q, times, axis=0)
    tau = np.column_stack([30 * np.sin(np.pi * times / 2), np.zeros_like(times)])  # the shoulder's peak at 1 s
    states = alerts.link_states(arm2, q, tau, np.array([45.0, 20.0]), qd_rad_s=qd,
                                velocity_limits_rad_s=np.array([10.0, 10.0]))
    assert states.worst_index is None and np.nanmax(states.torque_share) == pytest.approx(30 / 45, rel=1e-3)
    path = write_replay_html(tmp_path / "replay.html", arm2, times, q, alerts=states)
    page = open_page(browser, path.as_uri())
    try:
        assert not page.locator("#replay-plots").is_visible()  # on the button's demand only
        full = page.locator("#meshcat-pane").bounding_box()["width"]
        page.click("#replay-plots-button")
        titles = page.locator("#replay-plots .replay-plot-title").all_inner_texts()
        assert titles[0].split() == ["\u25a0", "shoulder", "\u25a0", "elbow"]
        assert [t.split(" (")[0] for t in titles[1:]] == ["joint angles, rad", "speed / its limit",
                                                           "torque / its limit"]
        assert "(0.00 to 1.05)" in titles[3]  # shares up to the limit line at least
        assert page.locator("#meshcat-pane").bounding_box()["width"] < full - 250  # beside the view, not over it
        page.click("#replay-play")
        cursors = []
        for t_set in (0.5, 1.5):
            page.fill("#replay-slider", str(t_set))
            page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")
            cursors.append(page.eval_on_selector_all("#replay-plots canvas", "cs => cs.map(c => +c.dataset.cursorX)"))
    finally:
        page.close()
    assert page.errors == []
    for t_set, xs in zip((0.5, 1.5), cursors, strict=True):
        assert len(xs) == 3 and all(x == pytest.approx(4 + 278 * t_set / 2.0, abs=1.0) for x in xs)


def test_the_screenshot_script_pictures_a_page_with_its_plots(browser, replay_page, tmp_path, arm2):
    import subprocess

    times, q = motion_2r()
    states = alerts.link_states(arm2, q, np.ones_like(q), np.array([45.0, 20.0]))
    with_plots = write_replay_html(tmp_path / "replay.html", arm2, times, q, alerts=states)
    shot = tmp_path / "shot.png"
    script = REPO / "scripts" / "screenshot.py"
    proc = subprocess.run([sys.executable, str(script), str(with_plots), str(shot), "--plots", "--time", "1"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    no_plots = subprocess.run([sys.executable, str(script), str(replay_page), str(shot), "--plots"],
                              capture_output=True, text=True, timeout=120)
    assert no_plots.returncode == 2 and "has no plots" in no_plots.stderr
    image = np.array(Image.open(shot).convert("RGB"))
    assert image.shape == (600, 960, 3) and orange(image).sum() > 300  # the arm, in a view beside the plots
    missing = subprocess.run([sys.executable, str(script), str(tmp_path / "none.html"), str(shot)],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2 and "no page" in missing.stderr


def test_the_safety_margin_is_drawn_round_each_obstacle(arm2):
    times, q = motion_2r()
    motion = Motion(arm2, times, q, obstacles=((0.3, -0.3, 0.05),), margin_m=0.01)
    _, commands = recorded_commands_of([motion])
    ring = [c for c in commands if c["type"] == "set_object" and c["path"] == "/meshcat/abc_traj/margins/0"]
    assert len(ring) == 1
    geometry = ring[0]["object"]["geometries"][0]
    points = np.frombuffer(geometry["data"]["attributes"]["position"]["array"].data, np.float32).reshape(-1, 3)
    plane_points = arm2.plane.to_plane(points.astype(float))
    np.testing.assert_allclose(np.hypot(*(plane_points - (0.3, -0.3)).T), 0.06, atol=1e-6)  # r 0.05 + 0.01 m
    _, without = recorded_commands_of([Motion(arm2, times, q, obstacles=((0.3, -0.3, 0.05),))])
    assert not any("/margins/" in c.get("path", "") for c in without)
