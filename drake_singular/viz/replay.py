"""Self-contained Meshcat HTML replays of a simulation log.

A replay re-poses the robot of the log in a fresh Diagram (MultibodyPlant +
SceneGraph + MeshcatVisualizer, never simulated) frame by frame, records every
frame into Meshcat's animation, and saves ``Meshcat.StaticHtml()``: one HTML file
with meshcat's JavaScript embedded, that plays (and loops) the motion offline.

On top of the robot it draws the desired and the actual paths of the operational
point, a marker at the desired point, and for every singularity an arrow at the
operational point along its singular direction, visible only while the
singularity is active.

The log is a mapping of numpy arrays (a dict, or the ``NpzFile`` of a saved log):
``t`` (N,) s, ``q`` (N,n) rad, and the string ``robot`` are required; the paths use
``p_WE``/``p_WE_desired`` (N,3) m, the arrows ``active`` (N,k), ``directions``
(N,k,6) unit ``[ω; v]`` in world and ``measure_names`` (k,). Unknown keys are
ignored.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Cylinder,
    Meshcat,
    MeshcatAnimation,
    MeshcatParams,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Rgba,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder

from drake_singular.robots import PLANAR_TASK_ROWS, RobotSpec, get_robot

__all__ = ["write_replay_html", "check_self_contained", "REPLAY_PREFIX", "VISUALIZER_PREFIX"]

#: Meshcat path under which the replay's own objects (paths, arrows) live.
REPLAY_PREFIX = "/replay"
#: MeshcatVisualizer prefix: the robot's links appear as /drake/visualizer/<model>/<body>.
VISUALIZER_PREFIX = "visualizer"

_REQUIRED = ("t", "q", "robot")

_DESIRED_RGBA = Rgba(0.15, 0.65, 0.25, 1.0)
_ACTUAL_RGBA = Rgba(0.85, 0.15, 0.15, 1.0)
# One colour per singularity, in log order (elbow, overhead, wrist for the PUMA).
_ARROW_RGBAS = (
    Rgba(0.95, 0.55, 0.05, 1.0),
    Rgba(0.55, 0.2, 0.8, 1.0),
    Rgba(0.05, 0.6, 0.85, 1.0),
    Rgba(0.8, 0.75, 0.1, 1.0),
)
_ARROW_LENGTH = 0.25  # m
_MAX_LINE_VERTICES = 2000
# A direction part ([ω] or [v]) shorter than this is not drawn.
_MIN_PART_NORM = 0.2
# Camera distance in units of the diagonal of the scene's bounding box.
_CAMERA_DISTANCE = 1.1


def _text(value) -> str:
    """A metadata string from a log entry (str, bytes or a 0-d numpy array)."""
    value = np.asarray(value)
    if value.ndim != 0:
        raise ValueError(f"expected a string, got an array of shape {value.shape}")
    value = value.item()
    return value.decode() if isinstance(value, bytes) else str(value)


def _check_log(log: Mapping) -> None:
    if not isinstance(log, Mapping) and not hasattr(log, "files"):
        raise TypeError(f"log must be a mapping of arrays, got {type(log).__name__}")
    keys = set(log.keys())
    missing = [key for key in _REQUIRED if key not in keys]
    if missing:
        raise ValueError(f"log lacks the key(s) {missing}; it has {sorted(keys)}")


def _interp_rows(t_new: np.ndarray, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Linear interpolation in time of every column of ``x`` (N, ...) at ``t_new``."""
    flat = x.reshape(x.shape[0], -1)
    out = np.stack([np.interp(t_new, t, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape((t_new.size,) + x.shape[1:])


def _sample_and_hold(t_new: np.ndarray, t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The last logged sample at or before each of ``t_new`` (for 0/1 flags)."""
    index = np.clip(np.searchsorted(t, t_new, side="right") - 1, 0, t.size - 1)
    return x[index]


def _decimate(points: np.ndarray) -> np.ndarray:
    stride = max(1, int(np.ceil(points.shape[0] / _MAX_LINE_VERTICES)))
    keep = points[::stride]
    if (points.shape[0] - 1) % stride:
        keep = np.vstack([keep, points[-1:]])
    return keep


def _cone_mesh(radius: float, height: float, sides: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (3×(sides+2)) and faces of a cone, base at z=0, apex at z=height."""
    angles = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    rim = np.stack([radius * np.cos(angles), radius * np.sin(angles), np.zeros(sides)])
    vertices = np.hstack([rim, [[0.0], [0.0], [height]], [[0.0], [0.0], [0.0]]])
    apex, centre = sides, sides + 1
    faces = []
    for i in range(sides):
        j = (i + 1) % sides
        faces.append((i, j, apex))
        faces.append((j, i, centre))
    return np.asfortranarray(vertices), np.asfortranarray(np.array(faces, dtype=np.int32).T)


def _add_arrow(meshcat: Meshcat, path: str, rgba: Rgba, *, rotational: bool) -> None:
    """An arrow along +z of ``path`` from its origin, ``_ARROW_LENGTH`` long.

    A rotational direction gets a ring around the shaft, to read as an axis.
    """
    head = 0.06
    shaft = _ARROW_LENGTH - head
    meshcat.SetObject(f"{path}/shaft", Cylinder(0.007, shaft), rgba)
    meshcat.SetTransform(f"{path}/shaft", RigidTransform([0.0, 0.0, shaft / 2]))
    vertices, faces = _cone_mesh(0.022, head)
    meshcat.SetTriangleMesh(f"{path}/head", vertices, faces, rgba)
    meshcat.SetTransform(f"{path}/head", RigidTransform([0.0, 0.0, shaft]))
    if rotational:
        angles = np.linspace(0.0, 2.0 * np.pi, 33)
        ring = np.stack([0.05 * np.cos(angles), 0.05 * np.sin(angles), np.full(33, 0.6 * shaft)])
        meshcat.SetLine(f"{path}/ring", np.asfortranarray(ring), 2.0, rgba)


def _frame_camera(meshcat: Meshcat, robot: RobotSpec, points: np.ndarray) -> None:
    """Points the camera at ``points`` (world, m): every body origin over the replay
    and the operational-point paths."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    if tuple(robot.task_rows) == PLANAR_TASK_ROWS:
        # An arm moving in the horizontal plane: look straight down at it.
        centre = 0.5 * (lo + hi)
        half = 0.55 * max(float(np.max(hi[:2] - lo[:2])), 0.5) + 0.15
        meshcat.Set2dRenderMode(
            X_WC=RigidTransform(RotationMatrix.MakeXRotation(-np.pi / 2), [0.0, 0.0, 3.0]),
            xmin=centre[0] - half,
            xmax=centre[0] + half,
            ymin=centre[1] - half,
            ymax=centre[1] + half,
        )
        return
    # Include the floor under the base, then view from the front-right, slightly above.
    lo = np.minimum(lo, [0.0, 0.0, 0.0])
    target = 0.5 * (lo + hi)
    extent = max(float(np.linalg.norm(hi - lo)), 0.5)
    view = np.array([1.0, -1.3, 0.6])
    meshcat.SetCameraPose(target + _CAMERA_DISTANCE * extent * view / np.linalg.norm(view), target)


def write_replay_html(
    log: Mapping, path: str | Path, *, fps: float = 32, meshcat: Meshcat | None = None
) -> Path:
    """Writes a looping, self-contained Meshcat replay of ``log`` to ``path`` (HTML).

    Args:
        log: the simulation log (see the module docstring); ``log["robot"]`` names
            the robot, a key of :data:`drake_singular.robots.ROBOTS`.
        path: the HTML file to write (its directory must exist).
        fps: frames per second of the recording; the log is linearly interpolated
            in time at these frames.
        meshcat: the Meshcat to record into. It is cleared first (scene and
            recording). If None, a private one bound to localhost is made.

    Returns:
        ``path`` as a Path.

    Raises:
        ValueError: a required key is missing, the robot is unknown, ``fps`` is not
            positive, or ``q`` does not match the robot.
    """
    _check_log(log)
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    robot = get_robot(_text(log["robot"]))
    t = np.asarray(log["t"], dtype=float).ravel()
    q = np.asarray(log["q"], dtype=float)
    if q.ndim != 2 or q.shape[0] != t.size or t.size == 0:
        raise ValueError(f"q must be (N, n) with N = len(t) = {t.size}, got {q.shape}")
    if meshcat is None:
        meshcat = Meshcat(MeshcatParams(host="localhost", port=0))
    meshcat.Delete()
    meshcat.DeleteRecording()
    scene = _Scene(robot, meshcat, fps)
    if q.shape[1] != scene.plant.num_positions():
        raise ValueError(
            f"q has {q.shape[1]} columns but {robot.name} has {scene.plant.num_positions()} "
            "positions"
        )
    # Frame k is shown at time k/fps after the log's first sample.
    n_frames = int(np.floor(float(t[-1] - t[0]) * fps + 1e-9)) + 1
    frame_t = t[0] + np.arange(n_frames) / fps
    markers = _Markers(meshcat, log, t, frame_t)
    body_origins = scene.record(_interp_rows(frame_t, t, q), markers)
    scene_points = [body_origins] + [
        p for p in (markers.p_actual, markers.p_desired) if p is not None
    ]
    _frame_camera(meshcat, robot, np.vstack(scene_points))
    scene.publish_recording()
    path = Path(path)
    path.write_text(meshcat.StaticHtml(), encoding="utf-8")
    return path


class _Scene:
    """The robot in a MultibodyPlant + SceneGraph + MeshcatVisualizer Diagram (never
    simulated), re-posed frame by frame into the visualizer's recording."""

    def __init__(self, robot: RobotSpec, meshcat: Meshcat, fps: float):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        plant.set_name("plant")
        scene_graph.set_name("scene_graph")
        self.instance = robot.add(plant)
        plant.Finalize()
        self.plant, self.fps = plant, fps
        self.visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            scene_graph,
            meshcat,
            MeshcatVisualizerParams(
                publish_period=1.0 / fps, role=Role.kIllustration, prefix=VISUALIZER_PREFIX
            ),
        )
        self.visualizer.set_name("meshcat_visualizer")
        self.diagram = builder.Build()
        self.diagram.set_name(f"{robot.name}_replay")
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)

    def record(self, frame_q: np.ndarray, markers: _Markers) -> np.ndarray:
        """Shows frame 0 as the static scene, records every frame; returns the body
        origins over the replay (m, W)."""
        self.plant.SetPositions(self.plant_context, frame_q[0])
        self.context.SetTime(0.0)
        self.diagram.ForcedPublish(self.context)
        markers.set(0, None)
        # MeshcatAnimation files a time under frame floor(time·fps); nudge each time
        # inside its frame so that rounding (e.g. 7/30·30 = 6.999…) cannot drop one.
        recording_t = (np.arange(len(frame_q)) + 1e-6) / self.fps
        bodies = [self.plant.get_body(index) for index in self.plant.GetBodyIndices(self.instance)]
        origins = []
        # Frames only go to the recording, not to (absent) live browsers.
        self.visualizer.StartRecording(False)
        for i, q in enumerate(frame_q):
            self.context.SetTime(recording_t[i])
            self.plant.SetPositions(self.plant_context, q)
            self.diagram.ForcedPublish(self.context)
            markers.set(i, recording_t[i])
            origins.extend(b.EvalPoseInWorld(self.plant_context).translation() for b in bodies)
        self.visualizer.StopRecording()
        return np.array(origins)

    def publish_recording(self) -> None:
        recording = self.visualizer.get_mutable_recording()
        recording.set_loop_mode(MeshcatAnimation.LoopMode.kLoopRepeat)
        # Drake requires a finite count; this is "forever" for a replay.
        recording.set_repetitions(1_000_000)
        self.visualizer.PublishRecording()


class _Markers:
    """The replay's own objects: the desired and actual paths of the operational point,
    the desired point, and one arrow per singular direction part (visible while active)."""

    def __init__(self, meshcat: Meshcat, log: Mapping, t: np.ndarray, frame_t: np.ndarray):
        self.meshcat = meshcat
        keys = set(log.keys())
        self.p_actual = np.asarray(log["p_WE"], dtype=float) if "p_WE" in keys else None
        self.p_desired = (
            np.asarray(log["p_WE_desired"], dtype=float) if "p_WE_desired" in keys else None
        )
        for name, points, rgba in (
            ("desired_path", self.p_desired, _DESIRED_RGBA),
            ("actual_path", self.p_actual, _ACTUAL_RGBA),
        ):
            if points is not None:
                vertices = np.asfortranarray(_decimate(points).T)
                meshcat.SetLine(f"{REPLAY_PREFIX}/{name}", vertices, 3.0, rgba)
        if self.p_desired is not None:
            meshcat.SetObject(f"{REPLAY_PREFIX}/desired_point", Sphere(0.015), _DESIRED_RGBA)
            self.frame_p_desired = _interp_rows(frame_t, t, self.p_desired)
        self.arrows: list[tuple[str, np.ndarray, np.ndarray]] = []  # path, (F, 3), (F,) bool
        if self.p_actual is not None and {"directions", "active"} <= keys:
            self.frame_p_actual = _interp_rows(frame_t, t, self.p_actual)
            self._add_arrows(log, t, frame_t)

    def _add_arrows(self, log: Mapping, t: np.ndarray, frame_t: np.ndarray) -> None:
        directions = np.asarray(log["directions"], dtype=float)
        names = (
            [_text(name) for name in np.asarray(log["measure_names"])]
            if "measure_names" in set(log.keys())
            else [f"singularity{k}" for k in range(directions.shape[1])]
        )
        # Held, not interpolated: a direction may flip sign between two samples.
        frame_directions = _sample_and_hold(frame_t, t, directions)
        frame_active = _sample_and_hold(frame_t, t, np.asarray(log["active"])).astype(bool)
        for k, name in enumerate(names):
            rgba = _ARROW_RGBAS[k % len(_ARROW_RGBAS)]
            for part, rotational in (("rotation", True), ("translation", False)):
                arrow_path = f"{REPLAY_PREFIX}/singular_directions/{name}/{part}"
                vectors = frame_directions[:, k, :3] if rotational else frame_directions[:, k, 3:]
                norms = np.linalg.norm(vectors, axis=1)
                if not np.any(norms > _MIN_PART_NORM):
                    continue
                _add_arrow(self.meshcat, arrow_path, rgba, rotational=rotational)
                visible = frame_active[:, k] & (norms > _MIN_PART_NORM)
                self.arrows.append((arrow_path, vectors, visible))

    def set(self, i: int, time_in_recording: float | None) -> None:
        """Poses the markers for frame ``i`` (None: the static scene)."""
        if self.p_desired is not None:
            self.meshcat.SetTransform(
                f"{REPLAY_PREFIX}/desired_point",
                RigidTransform(self.frame_p_desired[i]),
                time_in_recording=time_in_recording,
            )
        for arrow_path, vectors, visible in self.arrows:
            if visible[i]:
                R = RotationMatrix.MakeFromOneVector(vectors[i], 2)
                self.meshcat.SetTransform(
                    arrow_path,
                    RigidTransform(R, self.frame_p_actual[i]),
                    time_in_recording=time_in_recording,
                )
            self.meshcat.SetProperty(
                arrow_path, "visible", bool(visible[i]), time_in_recording=time_in_recording
            )


# A URL the browser would fetch: absolute http(s) or protocol-relative.
_URL = r"""(?:https?:)?//[^\s"'<>)]+"""
_FETCH_PATTERNS = (
    # HTML elements that load a resource.
    re.compile(
        r"""<(?:script|img|iframe|source|audio|video|embed|track|input)\b[^>]*?\bsrc\s*=\s*["']?("""
        + _URL
        + ")",
        re.IGNORECASE,
    ),
    re.compile(r"""<link\b[^>]*?\bhref\s*=\s*["']?(""" + _URL + ")", re.IGNORECASE),
    re.compile(r"""<object\b[^>]*?\bdata\s*=\s*["']?(""" + _URL + ")", re.IGNORECASE),
    # JavaScript modules and workers.
    re.compile(r"""\bimport\s*(?:[\w*${}\s,]+\s*from\s*)?["'](""" + _URL + ")"),
    re.compile(r"""\bimport\s*\(\s*["'`](""" + _URL + ")"),
    re.compile(r"""\bimportScripts\s*\(\s*["'`](""" + _URL + ")"),
    re.compile(r"""\bfetch\s*\(\s*["'`](""" + _URL + ")"),
    # CSS.
    re.compile(r"""@import\s+(?:url\(\s*)?["']?(""" + _URL + ")", re.IGNORECASE),
    re.compile(r"""\burl\(\s*["']?(""" + _URL + ")", re.IGNORECASE),
)


def check_self_contained(html: str) -> list[str]:
    """Every external URL that ``html`` would fetch when opened, in order of appearance.

    Looks for http(s) and protocol-relative (``//host``) URLs in resource-loading
    HTML attributes (``<script src>``, ``<link href>``, ``<img src>``, …), in
    JavaScript ``import``/``import()``/``importScripts``/``fetch`` of a literal, and
    in CSS ``@import``/``url()``. URLs that only appear as text (licence comments,
    XML namespaces) are not fetches and are not reported. An empty list means the
    page works offline.
    """
    found: list[tuple[int, str]] = []
    for pattern in _FETCH_PATTERNS:
        found.extend((match.start(1), match.group(1)) for match in pattern.finditer(html))
    urls: list[str] = []
    for _, url in sorted(found):
        if url not in urls:
            urls.append(url)
    return urls
