"""The replay page: the page's controls, and one self-contained HTML file of a recorded scene.

Every page has the same on-page controls (no need to open meshcat's own panel): play / pause, a
time slider with the motion's time, the speed (0.1× to 2×; motions shorter than
:data:`~abc_traj.replay.scene.SHORT_MOTION_WALL_S` start slowed, see
:func:`~abc_traj.replay.scene.default_speed`), a button back to the page's view, one that saves
the view as a PNG, and a panel of each motion's numbers (its ``panel`` lines) that is also the
legend. A link out of order at the current time (:mod:`abc_traj.replay.alerts`) is drawn over in
the colour of its state, and each motion's worst instant is marked on the time bar (a click goes
there); a button opens plots beside the view (joint angles, and speeds and torques as a share
of their limits) with a cursor at the current time. meshcat's own panel is hidden (its
animation controls would disagree with these: they count the pause before the motion and show
meshcat's speed, not the page's); a button shows it, without its animation folder, for its
background, lights and grid.

:func:`write_replay_html` (one motion) and :func:`write_motions_html` write one self-contained
HTML page (the meshcat viewer's JavaScript and every scene command are embedded, recorded by a
:class:`SceneRecorder`) that plays the motion when opened from disk, without a server or a network
connection. The live server (:mod:`abc_traj.replay.server`) serves the same page around a viewer
connected to it.
"""

from __future__ import annotations

import base64
import html
import json
import os
from collections.abc import Sequence
from pathlib import Path

import meshcat
import numpy as np
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk
from numpy.typing import ArrayLike

from ..io.outputs import write_text
from ..model.robot import PlanarArm
from .arm import _rgb_int
from .scene import (
    ALERT_RGB,
    MAX_SPEED,
    MIN_SPEED,
    MOTION_RGB,
    Motion,
    ReplayError,
    ReplayScene,
    _one_motion,
    build_motions_scene,
    default_speed,
)


class SceneRecorder:
    """A stand-in for meshcat's viewer window that keeps the scene in memory, without a server.

    ``meshcat.Visualizer(window=SceneRecorder())`` accepts every scene command and stores it as
    meshcat's server does (one object, its properties and a transform per node; the latest
    animation), except that setting a property again replaces its earlier value.
    :meth:`get_scene` — what ``Visualizer.static_html()`` calls — returns a self-contained HTML
    page that replays those commands in order, the animation last, with the page's controls.
    """

    def __init__(self, title: str = "MeshCat", caption: str = "", config: dict | None = None) -> None:
        self.tree = SceneTree()
        self.animation: bytes | None = None
        self.title = title
        self.caption = caption
        # what the page's controls need (see _page_config); by default a still scene
        self.config = config or {"hold_s": 0.0, "motion_s": 0.0, "speed": 1.0, "min_speed": MIN_SPEED,
                                 "max_speed": MAX_SPEED, "speed_note": "", "panels": []}
        self.web_url = ""
        self.zmq_url = ""

    def send(self, command) -> None:
        """Store one meshcat command (anything with a ``lower()`` giving its message)."""
        data = command.lower()
        packed = umsgpack.packb(data)
        kind = data["type"]
        path = [p for p in str(data.get("path", "")).split("/") if p]
        if kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_property":  # a newer value of a property replaces the older one
            node = find_node(self.tree, path)
            node.properties = [
                p for p in node.properties if umsgpack.unpackb(p)["property"] != data["property"]
            ]
            node.properties.append(packed)
        elif kind == "set_animation":
            self.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
                self.animation = None
        else:
            raise ValueError(f"a static page cannot hold the meshcat command '{kind}'")

    def commands(self) -> list[bytes]:
        """The stored msgpack messages in the order the page applies them."""
        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
        if self.animation is not None:
            out.append(self.animation)
        return out

    def get_scene(self) -> str:
        """The self-contained HTML page of the stored scene."""
        return _static_page(self.commands(), self.title, self.caption, self.config)

    def open(self) -> SceneRecorder:  # meshcat.Visualizer.open() calls this
        raise ReplayError("a recorded scene has no server to open; write it with write_replay_html")

    def close(self) -> None:
        """Nothing to close (there is no server)."""


_VIEWER_JS = Path(meshcat.__file__).resolve().parent / "viewer" / "dist" / "main.min.js"

# The page around the viewer: on-page controls (play / pause, time slider and readout, speed),
# the caption, and a panel of each motion's numbers. {viewer} is the viewer's script: inline
# with the scene commands for a page on disk, loaded from the server and connected live else.
_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>{title}</title>
<style>
body {{ margin: 0; font: 13px sans-serif; color: #222; }}
#meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#replay-caption {{ position: absolute; left: 10px; bottom: 44px; color: #333; pointer-events: none; }}
#replay-controls {{ position: absolute; left: 0; right: 0; bottom: 0; display: flex; gap: 10px;
  align-items: center; padding: 6px 10px; background: rgba(255, 255, 255, 0.88);
  border-top: 1px solid #bbb; }}
#replay-controls button {{ width: 64px; }}
#replay-controls input {{ accent-color: #666; }}  /* grey: no colour of the scene's */
#replay-slider {{ flex: 1; min-width: 60px; }}
#replay-time {{ font-variant-numeric: tabular-nums; white-space: nowrap; }}
#replay-speed {{ width: 70px; }}
#replay-speed-note {{ color: #555; white-space: nowrap; font-size: 11px; }}
#replay-controls .replay-tool {{ width: auto; padding: 1px 4px; white-space: nowrap; }}
.replay-worst {{ position: fixed; width: 4px; height: 22px; margin-left: -2px; cursor: pointer;
  border-radius: 2px; }}
#replay-plots {{ position: absolute; right: 0; top: 0; bottom: 40px; width: 300px; display: none;
  background: #fff; border-left: 1px solid #bbb; overflow: auto; font: 11px sans-serif; }}
#replay-plots canvas {{ display: block; margin: 2px 6px 8px; }}
#replay-plots .replay-plot-title {{ margin: 6px 6px 0; color: #333; }}
body.replay-with-plots #replay-plots {{ display: block; }}
body.replay-with-plots #meshcat-pane {{ width: calc(100vw - 301px); }}
.dg.main {{ display: none; }}  /* meshcat's own panel, until the page's button shows it */
body.replay-meshcat-panel .dg.main {{ display: block; }}
#replay-panel {{ position: absolute; max-width: 46vw; max-height: 40vh; overflow: auto; padding: 4px 8px;
  background: rgba(255, 255, 255, 0.75); border: 1px solid #bbb; border-radius: 4px;
  font: 11px monospace; white-space: pre; }}
#replay-panel summary {{ font: 12px sans-serif; cursor: pointer; }}
#replay-panel .replay-label {{ font: bold 12px sans-serif; }}
#replay-panel .replay-plan summary {{ font: bold 11px sans-serif; white-space: nowrap; }}
#replay-panel .replay-swatch {{ display: inline-block; width: 12px; height: 12px;
  margin-right: 5px; vertical-align: -1px; border: 1px solid #444; }}
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<div id="replay-caption">{caption}</div>
<details id="replay-panel" open><summary>numbers</summary></details>
<div id="replay-plots"></div>
<div id="replay-controls">
<button id="replay-play" type="button">Pause</button>
<input id="replay-slider" type="range" min="0" value="0" aria-label="time (s)">
<span id="replay-time"></span>
<label for="replay-speed">speed</label>
<input id="replay-speed" type="range" aria-label="speed (× real time)">
<span id="replay-speed-value"></span>
<span id="replay-speed-note"></span>
<button id="replay-reset-view" class="replay-tool" type="button" title="back to the page's view">Reset</button>
<button id="replay-plots-button" class="replay-tool" type="button" title="plots beside the view">plots</button>
<button id="replay-png" class="replay-tool" type="button" title="save the view as replay.png">PNG</button>
<button id="replay-meshcat" class="replay-tool" type="button" title="meshcat's own panel">meshcat</button>
</div>
<script type="application/json" id="replay-config">{config}</script>
{viewer}
<script>
{controls}
</script>
</body>
</html>
"""

_STATIC_VIEWER = """<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  // meshcat scene commands (msgpack, base64), applied in order; the animation comes last
  var commands = [
{commands}
  ];
  for (var i = 0; i < commands.length; i++) {{
    var text = atob(commands[i]);
    var bytes = new Uint8Array(text.length);
    for (var j = 0; j < text.length; j++) {{ bytes[j] = text.charCodeAt(j); }}
    viewer.handle_command_bytearray(bytes);
  }}
}})();
</script>"""

_LIVE_VIEWER = """<script src="main.min.js"></script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
viewer.connect();
</script>"""

# Drives meshcat's animator (viewer.animator: play(), pause(), seek(s), mixer.timeScale). The
# animation rests hold_s on the first pose, so the motion's time is the animator's minus hold_s.
_CONTROLS_JS = r"""
(function () {
  var config = JSON.parse(document.getElementById("replay-config").textContent);
  function $(id) { return document.getElementById(id); }
  var button = $("replay-play"), slider = $("replay-slider"), readout = $("replay-time");
  var speed = $("replay-speed"), speedValue = $("replay-speed-value");
  slider.max = config.motion_s;
  slider.step = "any";
  speed.min = config.min_speed;
  speed.max = config.max_speed;
  speed.step = 0.1;
  speed.value = config.speed;
  $("replay-speed-note").textContent = config.speed_note;
  var panel = $("replay-panel");
  // in the corner with the least of the motion; a bottom one clears the caption and controls
  var corner = (config.panel_corner || "top-left").split("-");
  panel.style[corner[0]] = corner[0] === "top" ? "10px" : "70px";
  panel.style[corner[1]] = "10px";
  var numbers = config.panels.some(function (p) { return p.lines.length > 0; });
  if (!numbers && config.panels.length < 2) { panel.style.display = "none"; }
  // One motion: its label and numbers. Several: one row each (label, f, feasibility) that opens
  // on its numbers, so that the panel stays small however many plans it lists.
  var several = config.panels.length > 1;
  config.panels.forEach(function (p, i) {
    var head = document.createElement(several ? "summary" : "div");
    head.className = "replay-label";
    if (p.colour) {
      var swatch = document.createElement("span");
      swatch.className = "replay-swatch";
      swatch.style.background = p.colour;
      head.appendChild(swatch);
    }
    // f and the feasibility, their first words: "f 5.451 = f_f ..." and "feasible NO (dense check)"
    var f = p.lines[0] && p.lines[0].indexOf("f ") === 0 ? p.lines[0].split(" = ")[0].trim() : "";
    var feasible = p.lines.filter(function (line) { return line.indexOf("feasible") === 0; })[0];
    feasible = feasible ? feasible.split(" ").slice(0, 2).join(" ") : "";
    var row = several ? [p.label, f, feasible].filter(Boolean).join("  \u00b7  ") : p.label;
    head.appendChild(document.createTextNode(row));
    if (!several) {
      panel.appendChild(head);
      panel.appendChild(document.createTextNode(p.lines.join("\n")));
      return;
    }
    var plan = document.createElement("details");
    plan.className = "replay-plan";
    plan.appendChild(head);
    plan.appendChild(document.createTextNode(p.lines.join("\n")));
    panel.appendChild(plan);
  });
  var mixer = null, dragging = false, viewSaved = false;
  function animator() {
    var a = window.viewer && viewer.animator;
    return a && a.actions.length ? a : null;
  }
  // The animation is the scene's last command: once it is there, the camera is where the page put
  // it, and the orbit controls keep that as the view to reset to.
  function saveView() {
    if (!viewSaved && animator() && viewer.controls) { viewer.controls.saveState(); viewSaved = true; }
  }
  function motionTime(a) {
    var t = a.actions.reduce(function (m, x) { return Math.max(m, x.time); }, 0) - config.hold_s;
    return Math.min(Math.max(t, 0), config.motion_s);
  }
  // Each link's state at the motion time t: its cylinder shown in the state's colour, or hidden.
  function lastAtOrBefore(times, t) {
    var lo = 0, hi = times.length - 1;
    while (lo < hi) { var mid = (lo + hi + 1) >> 1; if (times[mid] <= t) { lo = mid; } else { hi = mid - 1; } }
    return lo;
  }
  function colourLinks(t) {
    config.alerts.forEach(function (al) {
      var row = al.states[lastAtOrBefore(al.times, t)];
      al.shown = al.shown || [];
      row.forEach(function (state, j) {
        if (!al.paths[j] || al.shown[j] === state) { return; }
        var node = viewer.scene_tree.find(al.paths[j].split("/").filter(Boolean));
        if (state > 0) { node.set_property("color", al.colours[String(state)]); }
        node.set_property("visible", state > 0);
        al.shown[j] = state;
        viewer.set_dirty();
      });
    });
  }
  // The worst instant of each motion, marked over the time bar; a click goes there.
  var ticks = config.alerts.map(function (al) {
    var tick = document.createElement("div");
    tick.className = "replay-worst";
    tick.title = al.worst;
    tick.style.background = al.tick;
    tick.addEventListener("click", function () {
      var a = animator();
      if (!a) { return; }
      if (a.playing) { a.pause(); }
      a.seek(al.worst_s + config.hold_s);
      show();
    });
    document.body.appendChild(tick);
    return tick;
  });
  function placeTicks() {
    var box = slider.getBoundingClientRect();
    ticks.forEach(function (tick, i) {
      tick.style.left = (box.left + box.width * config.alerts[i].worst_s / Math.max(config.motion_s, 1e-12)) + "px";
      tick.style.top = (box.top + box.height / 2 - 11) + "px";
    });
  }
  window.addEventListener("resize", placeTicks);
  placeTicks();
  function show() {
    speedValue.textContent = Number(speed.value).toFixed(1) + "\u00d7";
    var a = animator();
    if (!a) { return; }
    saveView();
    placeTicks();  // the bar's layout settles as its readouts fill
    if (a.mixer !== mixer) { mixer = a.mixer; mixer.timeScale = Number(speed.value); }
    var t = motionTime(a);
    colourLinks(t);
    plotCursor(t);
    if (!dragging) { slider.value = t; }
    readout.textContent = "t = " + t.toFixed(3) + " s / " + config.motion_s.toFixed(3) + " s";
    button.textContent = a.playing ? "Pause" : "Play";
  }
  function tick() { show(); requestAnimationFrame(tick); }
  button.addEventListener("click", function () {
    var a = animator();
    if (!a) { return; }
    if (a.playing) { a.pause(); } else { a.play(); }
    show();
  });
  slider.addEventListener("pointerdown", function () { dragging = true; });
  slider.addEventListener("pointerup", function () { dragging = false; });
  slider.addEventListener("input", function () {
    var a = animator();
    if (!a) { return; }
    if (a.playing) { a.pause(); }
    a.seek(Number(slider.value) + config.hold_s);
    show();
  });
  speed.addEventListener("input", function () {
    if (mixer) { mixer.timeScale = Number(speed.value); }
    show();
  });
  $("replay-reset-view").addEventListener("click", function () {
    saveView();
    if (viewSaved) { viewer.controls.reset(); viewer.set_dirty(); }
  });
  $("replay-png").addEventListener("click", function () {
    var link = document.createElement("a");
    link.href = viewer.capture_image();  // the view as drawn now, without the page's bar and panel
    link.download = "replay.png";
    document.body.appendChild(link);
    link.click();
    link.remove();
  });
  // Plots beside the view: joint angles, and speeds and torques as a share of their limits (one
  // line a joint; several plans: each plan's largest share over its joints, in its colour), with a
  // cursor at the current time. Each is drawn once; a frame redraws only the cursor.
  var plotWidth = 286, plotHeight = 96, plots = [];
  var jointColours = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"];
  function addPlot(title, lines, limitLine) {
    var values = [];
    lines.forEach(function (line) { line.values.forEach(function (v) { if (v !== null) { values.push(v); } }); });
    if (!values.length) { return; }
    var lo = Math.min.apply(null, values), hi = Math.max.apply(null, values);
    if (limitLine) { lo = 0; hi = Math.max(hi, 1.05); }
    if (hi - lo < 1e-9) { hi = lo + 1; }
    var heading = document.createElement("div");
    heading.className = "replay-plot-title";
    heading.textContent = title + "  (" + lo.toPrecision(3) + " to " + hi.toPrecision(3) + ")";
    var canvas = document.createElement("canvas");
    canvas.width = plotWidth;
    canvas.height = plotHeight;
    $("replay-plots").appendChild(heading);
    $("replay-plots").appendChild(canvas);
    var g = canvas.getContext("2d");
    function x(t) { return 4 + (plotWidth - 8) * t / Math.max(config.motion_s, 1e-12); }
    function y(v) { return plotHeight - 4 - (plotHeight - 8) * (v - lo) / (hi - lo); }
    g.fillStyle = "#fff";
    g.fillRect(0, 0, plotWidth, plotHeight);
    g.strokeStyle = "#ccc";
    g.strokeRect(0.5, 0.5, plotWidth - 1, plotHeight - 1);
    if (limitLine) {
      g.setLineDash([4, 3]);
      g.strokeStyle = "#888";
      g.beginPath(); g.moveTo(0, y(1)); g.lineTo(plotWidth, y(1)); g.stroke();
      g.setLineDash([]);
    }
    lines.forEach(function (line) {
      g.strokeStyle = line.colour;
      g.lineWidth = 1.5;
      g.beginPath();
      var drawing = false;
      line.values.forEach(function (v, i) {
        if (v === null) { drawing = false; return; }
        if (drawing) { g.lineTo(x(line.times[i]), y(v)); } else { g.moveTo(x(line.times[i]), y(v)); drawing = true; }
      });
      g.stroke();
    });
    plots.push({canvas: canvas, background: g.getImageData(0, 0, plotWidth, plotHeight), x: x});
  }
  function columns(rows, j) { return rows.map(function (row) { return row[j]; }); }
  function largest(rows) {
    return rows.map(function (row) {
      var m = null;
      row.forEach(function (v) { if (v !== null && (m === null || v > m)) { m = v; } });
      return m;
    });
  }
  (function () {
    var curves = config.curves;
    if (!curves.length) { $("replay-plots-button").style.display = "none"; return; }
    if (curves.length === 1) {
      var c = curves[0];
      var perJoint = function (rows) {
        return c.joints.map(function (name, j) {
          return {values: columns(rows, j), times: c.times, colour: jointColours[j % jointColours.length]};
        });
      };
      var legend = document.createElement("div");
      legend.className = "replay-plot-title";
      legend.innerHTML = c.joints.map(function (name, j) {
        return '<span style="color:' + jointColours[j % jointColours.length] + '">\u25a0</span> ' +
          name.replace(/[&<>"]/g, function (ch) { return "&#" + ch.charCodeAt(0) + ";"; });
      }).join("  ");
      $("replay-plots").appendChild(legend);
      addPlot("joint angles, rad", perJoint(c.q), false);
      if (c.speed) { addPlot("speed / its limit", perJoint(c.speed), true); }
      if (c.torque) { addPlot("torque / its limit", perJoint(c.torque), true); }
    } else {
      var byPlan = function (key) {
        return curves.filter(function (c) { return c[key]; }).map(function (c) {
          return {values: largest(c[key]), times: c.times, colour: c.colour || "#333"};
        });
      };
      addPlot("largest speed / its limit, each plan", byPlan("speed"), true);
      addPlot("largest torque / its limit, each plan", byPlan("torque"), true);
    }
  })();
  function plotCursor(t) {
    if (!document.body.classList.contains("replay-with-plots")) { return; }
    plots.forEach(function (p) {
      var g = p.canvas.getContext("2d");
      g.putImageData(p.background, 0, 0);
      g.strokeStyle = "#d00";
      g.lineWidth = 1;
      var at = Math.round(p.x(t)) + 0.5;
      g.beginPath(); g.moveTo(at, 0); g.lineTo(at, plotHeight); g.stroke();
      p.canvas.dataset.cursorX = String(at);
    });
  }
  $("replay-plots-button").addEventListener("click", function () {
    document.body.classList.toggle("replay-with-plots");
    var right = corner[1] === "right" && document.body.classList.contains("replay-with-plots");
    panel.style.right = right ? "311px" : (corner[1] === "right" ? "10px" : "");
    window.dispatchEvent(new Event("resize"));  // the viewer fits its canvas to the narrower pane
    show();
  });
  $("replay-meshcat").addEventListener("click", function () {
    var folder = viewer.animator && viewer.animator.folder;
    if (folder && folder.domElement.parentElement) { folder.domElement.parentElement.style.display = "none"; }
    document.body.classList.toggle("replay-meshcat-panel");
  });
  show();
  requestAnimationFrame(tick);
})();
"""


def _hex(rgb: Sequence[float]) -> str:
    return f"#{_rgb_int(rgb):06x}"


def _page_config(motions: Sequence[Motion], scene: ReplayScene) -> dict:
    """What the page's controls and panel need: times, speeds and each motion's numbers."""
    speed = default_speed(scene.motion_duration_s)
    if speed < 1.0:
        note = (f"default {speed:.1f}\u00d7, slowed so that the {scene.motion_duration_s:.2f} s motion "
                f"lasts {scene.motion_duration_s / speed:.1f} s")
    else:
        note = "default 1.0\u00d7 (real time)"
    compare = len(motions) > 1
    panels = [
        {"label": m.label or _robot_name(m.arm), "lines": list(m.panel),
         "colour": _hex(MOTION_RGB[i % len(MOTION_RGB)]) if compare else None}
        for i, m in enumerate(motions)
    ]
    return {"hold_s": scene.hold_s, "motion_s": scene.motion_duration_s, "speed": speed,
            "min_speed": MIN_SPEED, "max_speed": MAX_SPEED, "speed_note": note, "panels": panels,
            "panel_corner": scene.panel_corner,
            "alerts": [_alerts_config(m, paths, panels[i]["label"], panels[i]["colour"])
                       for i, (m, paths) in enumerate(zip(motions, scene.alert_paths, strict=True)) if paths],
            "curves": [_curves_config(m, panels[i]["label"], panels[i]["colour"])
                       for i, m in enumerate(motions) if m.alerts is not None]}


PLOT_POINTS = 400  # samples of each curve the page plots, at most


def _curves_config(motion: Motion, label: str, colour: str | None) -> dict:
    """A motion's curves for the page's plots: joint angles (rad), and speeds and torques as a
    share of their limits (None where a joint has none), at up to :data:`PLOT_POINTS` of its samples."""
    picks = np.unique(np.linspace(0, len(motion.times_s) - 1, PLOT_POINTS).round().astype(int))

    def rows(values: np.ndarray | None) -> list | None:
        """Shares at the picked samples, None where a joint has no limit (JSON has no NaN)."""
        if values is None or np.isnan(values).all():
            return None
        return [[None if np.isnan(v) else round(float(v), 5) for v in row] for row in values[picks]]

    return {"label": label, "colour": colour, "joints": list(motion.arm.joint_names),
            "times": np.round(motion.times_s[picks] - motion.times_s[0], 6).tolist(),
            "q": np.round(motion.q[picks], 5).tolist(),
            "torque": rows(motion.alerts.torque_share), "speed": rows(motion.alerts.speed_share)}


def _alerts_config(motion: Motion, paths: list[str], label: str, colour: str | None) -> dict:
    """A motion's link states for the page: the times (s from its start) where any link's state
    changes, the states from each, the cylinders that show them, their colours and the worst instant."""
    states, times = motion.alerts.states, motion.times_s - motion.times_s[0]
    changes = np.flatnonzero(np.r_[True, np.any(states[1:] != states[:-1], axis=1)])
    worst = motion.alerts.worst_index
    return {"paths": paths, "times": times[changes].tolist(), "states": states[changes].tolist(),
            "colours": {str(k): [*rgb, 0.6] for k, rgb in ALERT_RGB.items()},
            "worst_s": float(times[worst]), "worst": f"{label}: worst at t = {times[worst]:.3f} s, "
            f"{motion.alerts.worst}", "tick": colour or _hex(ALERT_RGB[int(states[worst].max())])}


def _controls_page(title: str, caption: str, config: dict, viewer: str) -> str:
    text = json.dumps(config).replace("</", "<\\/")  # never ends the script element early
    return _PAGE.format(title=html.escape(title), caption=html.escape(caption), config=text,
                        viewer=viewer, controls=_CONTROLS_JS)


def _static_page(commands: list[bytes], title: str, caption: str, config: dict) -> str:
    viewer_js = _VIEWER_JS.read_text(encoding="utf-8")
    if "</script" in viewer_js.lower():  # would end the inline script early
        raise ReplayError("the meshcat viewer script cannot be embedded inline")
    encoded = ",\n".join(f'"{base64.b64encode(c).decode("ascii")}"' for c in commands)
    viewer = _STATIC_VIEWER.format(viewer_js=viewer_js, commands=encoded)
    return _controls_page(title, caption, config, viewer)


def _robot_name(arm: PlanarArm) -> str:
    return arm.model.name or arm.urdf_path.stem


def _describe(motions: Sequence[Motion], scene: ReplayScene) -> tuple[str, str]:
    names = ", ".join(dict.fromkeys(_robot_name(m.arm) for m in motions))
    if len(motions) == 1:
        what = f"{names}: {scene.motion_duration_s:.2f} s motion"
    else:
        what = f"{len(motions)} motions of {names} on one time axis, the longest {scene.motion_duration_s:.2f} s"
    return f"abc-traj replay: {names}", f"{what} (loops; drag to orbit)"



def motions_html(motions: Sequence[Motion], **options) -> str:
    """The self-contained replay page of one or several motions as a string.

    ``options`` are those of :func:`build_motions_scene`. The page embeds the meshcat viewer's
    JavaScript and all scene commands, needs neither a server nor a network connection, and
    carries its own controls: play / pause, a time slider with the motion's time, the speed.
    """
    recorder = SceneRecorder()
    scene = build_motions_scene(meshcat.Visualizer(window=recorder), motions, **options)
    recorder.title, recorder.caption = _describe(motions, scene)
    recorder.config = _page_config(motions, scene)
    return recorder.get_scene()


def replay_html(
    arm: PlanarArm,
    times_s: ArrayLike,
    q: ArrayLike,
    *,
    label: str = "",
    panel: Sequence[str] = (),
    **scene_options,
) -> str:
    """The self-contained replay page of one motion as a string (see :func:`motions_html`).

    Parameters
    ----------
    arm, times_s, q, **scene_options
        As for :func:`build_scene` (``times_s`` (N,) in s, ``q`` (N, n) in rad).
    label, panel
        The motion's name and the lines of numbers shown in the page's panel.
    """
    motion, options = _one_motion(arm, times_s, q, label, panel, scene_options)
    return motions_html([motion], **options)


def write_replay_html(
    path: str | os.PathLike,
    arm: PlanarArm,
    times_s: ArrayLike,
    q: ArrayLike,
    **scene_options,
) -> Path:
    """Write the self-contained replay page (see :func:`replay_html`) to ``path``.

    The page is written to a temporary file next to ``path`` and renamed over it, so an error
    never leaves a half-written page behind. Missing parent folders are created.

    Parameters
    ----------
    path : str or path-like
        Where to write the page (e.g. ``out/replay.html``).
    arm, times_s, q, **scene_options
        As for :func:`replay_html` (``times_s`` (N,) in s, ``q`` (N, n) in rad).

    Returns
    -------
    Path
        ``path``.
    """
    return write_text(Path(path), replay_html(arm, times_s, q, **scene_options))


def write_motions_html(path: str | os.PathLike, motions: Sequence[Motion], **options) -> Path:
    """Write the self-contained page of several motions (see :func:`motions_html`) to ``path``,
    as :func:`write_replay_html` does."""
    return write_text(Path(path), motions_html(motions, **options))
