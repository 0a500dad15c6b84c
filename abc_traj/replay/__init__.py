"""Browser replay of planned motions with meshcat.

A motion (joint angles ``q`` (N, n) in rad at times ``times_s`` (N,) in s) is drawn into a meshcat
scene and shown in one of two ways, both with the same on-page controls (play / pause, a time
slider, the speed) and a panel of each motion's numbers:

* a self-contained HTML page that plays from disk without a server or a network
  (:func:`write_replay_html`, :func:`write_motions_html`);
* a live meshcat server on 127.0.0.1 only (:func:`serve_replay`, :func:`serve_motions`,
  :func:`serve_until_interrupted`).

Modules
-------
scene   :class:`Motion`, :func:`build_scene` and :func:`build_motions_scene`: scenery, camera, animation.
arm     Drawing one arm (URDF visuals or cylinders) and its pose at each key frame.
page    The page's controls, :class:`SceneRecorder` and the self-contained page.
server  The live server (run as ``python -m abc_traj.replay.server``) and :class:`ReplayServer`.
"""

from __future__ import annotations

from .page import SceneRecorder, motions_html, replay_html, write_motions_html, write_replay_html
from .scene import Motion, ReplayError, ReplayScene, build_motions_scene, build_scene, default_speed

_SERVER_NAMES = (
    "LOCALHOST",
    "ReplayServer",
    "serve_motions",
    "serve_replay",
    "serve_until_interrupted",
    "wait_until_interrupted",
)

__all__ = [
    "ReplayError",
    "Motion",
    "ReplayScene",
    "SceneRecorder",
    "build_scene",
    "build_motions_scene",
    "default_speed",
    "replay_html",
    "write_replay_html",
    "write_motions_html",
    "motions_html",
    *_SERVER_NAMES,
]


def __getattr__(name: str):
    # The live server's names are loaded on first use: `python -m abc_traj.replay.server` imports
    # this package before it runs the module, and importing the module here as well would leave a
    # second copy of it in that process.
    if name in _SERVER_NAMES:
        from . import server

        return getattr(server, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
