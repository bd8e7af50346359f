"""The take as a Foxglove scene: Foxglove's well-known schemas written beside the session's own channels.

``session.mcap`` keeps every ``stargazer.*`` JSON channel; :class:`FoxgloveScene` adds channels
on the official ``foxglove.*`` Protobuf schemas (the ``foxglove-schemas-protobuf`` package), so
Foxglove's 3D, Image and Log panels show the take (layout: ``foxglove_layout.json`` beside this
file).  The session calls it at a few points::

    scene = FoxgloveScene(log, kin, size=(640, 360), props=scenario.props)
    scene.observe(topic, msg)                  # every JSON message the session logs (instructor, events, shots)
    scene.robot(t, q)                          # as often as you like: /tf at ``transforms_hz``, statics each second
    scene.plan(t, request, result, q, keepout) # each planner tick: frustum, subject, framing target, horizon, keep-out
    spec = scene.image_spec(index, fps)        # (width, height, quality) for the frames the log keeps, else None
    scene.image(t, jpeg, zoom, (w, h))         # foxglove.CompressedImage + foxglove.CameraCalibration

Topics (all in the robot base frame ``base``; metres; camera frames with OpenCV axes, +x right,
+y down, +z forward, as Foxglove's ``CameraCalibration`` expects):

=========================== ========================== ======================================================
topic                       schema                     what
=========================== ========================== ======================================================
``/tf``                     foxglove.FrameTransforms   ``base`` -> ``panda_link0`` ... ``panda_link8`` ->
                                                       ``camera_optical`` (and ``panda_hand``), each link
                                                       relative to its parent, from pinocchio FK; the
                                                       sensing camera ``sensing_camera_optical`` if calibrated
``/scene/workcell``         foxglove.SceneUpdate       workbench, robot stand, props, the scenario's named points
``/scene/robot``            foxglove.SceneUpdate       the arm from cylinders and spheres locked to its link frames
``/scene/instructor``       foxglove.SceneUpdate       the sensed skeleton (``/instructor``)
``/scene/instructor/truth`` foxglove.SceneUpdate       the simulated instructor's true skeleton
``/scene/keepout``          foxglove.SceneUpdate       the keep-out spheres the stream checks
``/scene/camera``           foxglove.SceneUpdate       the frustum at the current zoom, the subject point and
                                                       the framing target (the ray through the image point
                                                       the subject should sit on)
``/scene/plan``             foxglove.SceneUpdate       the planner's horizon as the camera's future path
``/camera/image``           foxglove.CompressedImage   JPEG frames of the robot camera (``image_fps``, small)
``/camera/calibration``     foxglove.CameraCalibration pinhole K of those frames at their zoom
``/session/log``            foxglove.Log               session events and shot changes, with levels
=========================== ========================== ======================================================
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping

import numpy as np

#: topic -> Foxglove schema name (see the module docstring)
TOPICS: dict[str, str] = {
    "/tf": "foxglove.FrameTransforms",
    "/scene/workcell": "foxglove.SceneUpdate",
    "/scene/robot": "foxglove.SceneUpdate",
    "/scene/instructor": "foxglove.SceneUpdate",
    "/scene/instructor/truth": "foxglove.SceneUpdate",
    "/scene/keepout": "foxglove.SceneUpdate",
    "/scene/camera": "foxglove.SceneUpdate",
    "/scene/plan": "foxglove.SceneUpdate",
    "/camera/image": "foxglove.CompressedImage",
    "/camera/calibration": "foxglove.CameraCalibration",
    "/session/log": "foxglove.Log",
}

BASE = "base"
CAMERA = "camera_optical"
SENSING_CAMERA = "sensing_camera_optical"
#: the link frames published on /tf, each with its parent
LINKS: tuple[tuple[str, str], ...] = (
    ("panda_link0", BASE),
    *((f"panda_link{i}", f"panda_link{i - 1}") for i in range(1, 9)),
    ("panda_hand", "panda_link8"),
)

#: session event kinds logged as warnings / errors on /session/log (others are INFO)
WARNING_KINDS = frozenset({"stop", "hold", "recover", "behind", "video", "camera", "interrupted", "keepout", "limit"})
ERROR_KINDS = frozenset({"error", "reload_error"})


@dataclass(frozen=True)
class FoxgloveOptions:
    """What :class:`FoxgloveScene` writes; ``enabled=False`` writes none of it."""

    enabled: bool = True
    #: rate of /tf (Hz of session time)
    transforms_hz: float = 30.0
    #: rate of /camera/image (a frame every round(fps / image_fps) video frames)
    image_fps: float = 5.0
    #: width of the logged JPEG (height keeps the video's aspect)
    image_width: int = 320
    image_quality: int = 60
    #: the static scene (workcell, robot shapes) is written again this often, so a seek or a cut log has it
    static_period: float = 1.0


_CLASSES = ("CameraCalibration", "Color", "CompressedImage", "FrameTransform", "FrameTransforms", "LinePrimitive", "Log",
            "Point3", "Pose", "Quaternion", "SceneEntity", "SceneUpdate", "Vector3")


def _schemas():
    """The official Protobuf classes this module writes, as attributes (``pb.SceneUpdate``)."""
    from types import SimpleNamespace

    return SimpleNamespace(**{name: message_class(f"foxglove.{name}") for name in _CLASSES})


def message_class(schema_name: str):
    """The official Protobuf class of a ``foxglove.*`` schema name (``foxglove.SceneUpdate`` -> ``SceneUpdate``)."""
    import importlib

    name = schema_name.split(".", 1)[1]
    return getattr(importlib.import_module(f"foxglove_schemas_protobuf.{name}_pb2"), name)


def read_foxglove(path: str | Path, topics=None) -> Iterator[tuple[str, int, Any]]:
    """``(topic, log_time ns, decoded message)`` of every ``foxglove.*`` channel, with the official classes;
    stops at the last complete chunk of a truncated log, like :func:`~.log.read_log`."""
    from .log import read_records

    wanted = set(topics) if topics is not None else None
    classes: dict[str, Any] = {}
    for ch, schema, rec in read_records(path):
        if schema is None or not schema.name.startswith("foxglove.") or ch.message_encoding != "protobuf":
            continue
        if wanted is not None and ch.topic not in wanted:
            continue
        cls = classes.get(schema.name) or classes.setdefault(schema.name, message_class(schema.name))
        msg = cls()
        msg.ParseFromString(rec.data)
        yield ch.topic, rec.log_time, msg


def _quat(R: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix, w >= 0."""
    import pinocchio as pin

    q = pin.Quaternion(np.asarray(R, float))
    q.normalize()
    x, y, z, w = q.x, q.y, q.z, q.w
    return (-x, -y, -z, -w) if w < 0 else (x, y, z, w)


def _z_to(v: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the rotation taking +z onto ``v``."""
    import pinocchio as pin

    q = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), np.asarray(v, float) / np.linalg.norm(v))
    return (q.x, q.y, q.z, q.w)


def pinhole_k(width: int, height: int, fov_rad: float) -> list[float]:
    """Row-major 3x3 K of a pinhole camera of horizontal field of view ``fov_rad`` (square pixels)."""
    f = (width / 2.0) / math.tan(fov_rad / 2.0)
    return [f, 0.0, width / 2.0, 0.0, f, height / 2.0, 0.0, 0.0, 1.0]


def _guarded(method):
    """A scene method whose exception goes to ``faults(t, "foxglove", err)``: the picture never stops the take."""
    import functools

    @functools.wraps(method)
    def wrapper(self, t, *args, **kwargs):
        if not self.enabled:
            return None
        try:
            return method(self, t, *args, **kwargs)
        except Exception as err:
            if self.faults is None:
                raise
            when = t if isinstance(t, (int, float)) else (args[0].get("t", 0.0) if args and isinstance(args[0], Mapping) else 0.0)
            self.faults(float(when or 0.0), "foxglove", err)
            return None

    return wrapper


class FoxgloveScene:
    """Writes the ``foxglove.*`` channels of one take into its :class:`~.log.SessionLog`.

    ``faults(t, where, err)``, when given, receives what a method raised (it then returns None);
    without it, errors raise.
    """

    def __init__(self, log, kin, options: FoxgloveOptions | None = None, *, size: tuple[int, int] = (640, 360),
                 props: Mapping[str, Any] | None = None, sensing_camera: np.ndarray | None = None, faults=None):
        self.log = log
        self.faults = faults
        self.kin = kin
        self.options = options or FoxgloveOptions()
        self.enabled = self.options.enabled
        self.size = (int(size[0]), int(size[1]))
        self.props = {str(k): np.asarray(v, float) for k, v in (props or {}).items()}
        self.sensing_camera = None if sensing_camera is None else np.asarray(sensing_camera, float)
        self.zoom: float | None = None  # the video's eased zoom, once a frame told it
        self._last_tf = -math.inf
        self._last_static = -math.inf
        self._pb = None
        if self.enabled:
            self._pb = _schemas()
            self._frame_ids = [self.kin.model.getFrameId(name) for name, _ in LINKS]
            self._parent_ids = [None if parent == BASE else self.kin.model.getFrameId(parent) for _, parent in LINKS]
            self._link8 = self.kin.model.getFrameId("panda_link8")

    @classmethod
    def for_session(cls, log, kin, cfg, source, faults=None) -> "FoxgloveScene":
        """The scene of a take: its options, video size, the scenario's named points and the sensing camera."""
        scenario = getattr(source, "scenario", None)
        props = getattr(scenario, "props", None)
        T = None
        if getattr(cfg, "sensing_camera", None):
            from ...sensing.calibration import load_camera_model

            cam = load_camera_model(cfg.sensing_camera)  # a CameraModel, or its checked fields as a mapping
            T = np.asarray(cam["T_base_camera"] if isinstance(cam, Mapping) else cam.T_base_camera, float)
        return cls(log, kin, getattr(cfg, "foxglove", None), size=tuple(cfg.size),
                   props=props if isinstance(props, Mapping) else None, sensing_camera=T, faults=faults)

    # ------------------------------------------------------------------ building blocks
    # (fields are set in place: building nested messages and copying them in costs several times more)
    def _stamp_into(self, ts, t: float) -> None:
        ns = self.log.stamp_ns(t)
        ts.seconds, ts.nanos = ns // 1_000_000_000, ns % 1_000_000_000

    def _stamp(self, t: float):
        from google.protobuf.timestamp_pb2 import Timestamp

        ts = Timestamp()
        self._stamp_into(ts, t)
        return ts

    @staticmethod
    def _set(msg, p=(0.0, 0.0, 0.0), q=None, rgba=None) -> None:
        """``msg.pose`` at ``p`` (orientation ``q`` as x, y, z, w; identity if None), ``msg.color`` = ``rgba``."""
        pose = msg.pose
        pos = pose.position
        pos.x, pos.y, pos.z = float(p[0]), float(p[1]), float(p[2])
        o = pose.orientation
        if q is None:
            o.w = 1.0
        else:
            o.x, o.y, o.z, o.w = float(q[0]), float(q[1]), float(q[2]), float(q[3])
        if rgba is not None:
            c = msg.color
            c.r, c.g, c.b, c.a = float(rgba[0]), float(rgba[1]), float(rgba[2]), float(rgba[3])

    def _entity(self, up, t: float, eid: str, frame: str = BASE, lifetime: float | None = None, locked: bool = False):
        e = up.entities.add(frame_id=frame, id=eid, frame_locked=locked)
        self._stamp_into(e.timestamp, t)
        if lifetime:
            e.lifetime.seconds, e.lifetime.nanos = int(lifetime), int(round((lifetime % 1) * 1e9))
        return e

    def _sphere(self, e, center, diameter: float, rgba) -> None:
        m = e.spheres.add()
        self._set(m, center, rgba=rgba)
        m.size.x = m.size.y = m.size.z = float(diameter)

    def _cube(self, e, center, size, rgba, q=None) -> None:
        m = e.cubes.add()
        self._set(m, center, q, rgba)
        m.size.x, m.size.y, m.size.z = float(size[0]), float(size[1]), float(size[2])

    def _cylinder(self, e, center, diameter: float, height: float, rgba, q=None) -> None:
        m = e.cylinders.add(bottom_scale=1.0, top_scale=1.0)
        self._set(m, center, q, rgba)
        m.size.x = m.size.y = float(diameter)
        m.size.z = float(height)

    def _lines(self, e, kind: str, points, thickness: float, rgba, indices=()) -> None:
        m = e.lines.add(type=getattr(self._pb.LinePrimitive, kind), thickness=thickness, scale_invariant=False)
        self._set(m, rgba=rgba)
        add = m.points.add
        for p in np.asarray(points, float).tolist():
            add(x=p[0], y=p[1], z=p[2])
        if len(indices):
            m.indices.extend(indices)

    def _text(self, e, at, text: str, size: float = 12.0, rgba=(1, 1, 1, 1)) -> None:
        m = e.texts.add(billboard=True, font_size=size, scale_invariant=True, text=text)
        self._set(m, at, rgba=rgba)

    def _update(self):
        return self._pb.SceneUpdate()

    # ------------------------------------------------------------------ transforms
    def transforms(self, t: float, q) -> Any:
        """The ``foxglove.FrameTransforms`` of configuration ``q`` at session time ``t`` (each link from its parent)."""
        import pinocchio as pin

        kin = self.kin
        pin.framesForwardKinematics(kin.model, kin.data, np.asarray(q, float))
        oMf = kin.data.oMf
        ns = self.log.stamp_ns(t)
        sec, nsec = ns // 1_000_000_000, ns % 1_000_000_000
        out = self._pb.FrameTransforms()

        def add(parent: str, child: str, M) -> None:
            p, r = M.translation, _quat(M.rotation)
            tf = out.transforms.add(parent_frame_id=parent, child_frame_id=child)
            tf.timestamp.seconds, tf.timestamp.nanos = sec, nsec
            tr, ro = tf.translation, tf.rotation
            tr.x, tr.y, tr.z = float(p[0]), float(p[1]), float(p[2])
            ro.x, ro.y, ro.z, ro.w = r

        for (name, parent), fid, pid in zip(LINKS, self._frame_ids, self._parent_ids):
            add(parent, name, oMf[fid] if pid is None else oMf[pid].actInv(oMf[fid]))
        add("panda_link8", CAMERA, oMf[self._link8].actInv(oMf[kin.camera_frame]))
        if self.sensing_camera is not None:
            add(BASE, SENSING_CAMERA, pin.SE3(self.sensing_camera))
        return out

    @_guarded
    def robot(self, t: float, q) -> None:
        """/tf for the arm at ``q`` (at most ``transforms_hz``), and the static scene every ``static_period``."""
        if t - self._last_static >= self.options.static_period - 1e-9:
            self._last_static = t
            self._static(t)
        if t - self._last_tf >= 0.9 / self.options.transforms_hz:  # callers tick on a 1 ms grid
            self._last_tf = t
            self.log.write_protobuf("/tf", self.transforms(t, q), t)

    # ------------------------------------------------------------------ static scene
    def _static(self, t: float) -> None:
        from ...robot import scene

        wood, leg = (0.78, 0.68, 0.55, 1.0), (0.35, 0.3, 0.25, 1.0)
        up = self._update()
        table = self._entity(up, t, "workbench")
        tb = scene.TABLE
        hx, hy = tb.size[0] / 2, tb.size[1] / 2
        top = float(tb.center[2])
        self._cube(table, (tb.center[0], tb.center[1], top - tb.thickness / 2), (tb.size[0], tb.size[1], tb.thickness), wood)
        for sx in (-1, 1):
            for sy in (-1, 1):
                self._cube(table, (tb.center[0] + sx * (hx - 0.05), tb.center[1] + sy * (hy - 0.05),
                                   top - tb.thickness - tb.leg_height / 2), (0.05, 0.05, tb.leg_height), leg)
        floor_z = top - tb.thickness - tb.leg_height
        self._cylinder(table, (0.0, 0.0, floor_z / 2), 0.24, -floor_z, (0.2, 0.2, 0.22, 1.0))  # the robot's stand
        props = self._entity(up, t, "props")
        for name, prop in scene.PROPS.items():
            if prop.shape == "box":
                self._cube(props, prop.center, [2 * s for s in prop.size], prop.rgba)
            else:
                self._cylinder(props, prop.center, 2 * prop.size[0], 2 * prop.size[1], prop.rgba)
            self._text(props, prop.top + np.array([0.0, 0.0, 0.03]), name, 11.0)
        points = self._entity(up, t, "scenario_points")
        for name, p in self.props.items():
            if p.shape == (3,) and np.all(np.isfinite(p)):
                self._sphere(points, p, 0.02, (1.0, 0.6, 0.1, 0.9))
                self._text(points, p + np.array([0.0, 0.0, 0.04]), name, 10.0, (1.0, 0.8, 0.5, 1.0))
        self.log.write_protobuf("/scene/workcell", up, t)
        self.log.write_protobuf("/scene/robot", self._robot_shapes(t), t)

    def _robot_shapes(self, t: float):
        """One entity per link, locked to its frame: a sphere at the joint, a cylinder to the next joint."""
        import pinocchio as pin

        kin = self.kin
        pin.framesForwardKinematics(kin.model, kin.data, np.zeros(kin.nq))
        oMf = kin.data.oMf
        white, grey = (0.92, 0.92, 0.94, 1.0), (0.3, 0.3, 0.33, 1.0)
        up = self._update()
        names = [n for n, _ in LINKS]
        for i, (name, _) in enumerate(LINKS[:-1]):
            e = self._entity(up, t, f"robot/{name}", frame=name, locked=True)
            self._sphere(e, (0, 0, 0), 0.11 if i < 8 else 0.08, grey if i % 2 else white)
            if i + 1 < len(names) - 1:  # the segment to the next link's origin, fixed in this link's frame
                v = oMf[self._frame_ids[i]].actInv(oMf[self._frame_ids[i + 1]]).translation
                n = float(np.linalg.norm(v))
                if n > 1e-3:
                    self._cylinder(e, v / 2, 0.09, n, white, _z_to(v))
        cam = self._entity(up, t, "robot/camera", frame=CAMERA, locked=True)  # the phone, landscape
        self._cube(cam, (0.0, 0.0, -0.006), (0.15, 0.072, 0.008), (0.1, 0.1, 0.12, 1.0))
        self._sphere(cam, (0.0, 0.0, 0.0), 0.012, (0.2, 0.6, 1.0, 1.0))
        return up

    # ------------------------------------------------------------------ what the session logs
    @_guarded
    def observe(self, topic: str, msg: Mapping[str, Any]) -> None:
        """Mirror a JSON message the session logs: skeletons, events and shots, the video's zoom."""
        if topic == "/instructor":
            self.instructor(float(msg.get("t", 0.0)), msg.get("joints") or {}, truth=False)
        elif topic == "/instructor/truth":
            self.instructor(float(msg.get("t", 0.0)), msg.get("joints") or {}, truth=True)
        elif topic == "/session/event":
            kind = str(msg.get("kind", ""))
            level = "ERROR" if kind in ERROR_KINDS else "WARNING" if kind in WARNING_KINDS else "INFO"
            self.log_line(float(msg.get("t", 0.0)), level, f"{kind}: {msg.get('message', '')}", f"stargazer.{kind or 'event'}")
        elif topic == "/director/shot":
            mods = msg.get("modifiers") or {}
            text = (f"shot {msg.get('shot')} ({mods.get('framing', 'normal')}, {mods.get('angle', 'standard')}, "
                    f"{msg.get('movement', 'track')})" + (f" after cue {msg['cue']}" if msg.get("cue") else ""))
            self.log_line(float(msg.get("t", 0.0)), "INFO", text, "stargazer.shot")
        elif topic == "/camera/frame" and msg.get("zoom") is not None:
            self.zoom = float(msg["zoom"])

    def log_line(self, t: float, level: str, message: str, name: str = "stargazer") -> None:
        """One ``foxglove.Log`` line on /session/log (``level``: DEBUG, INFO, WARNING, ERROR, FATAL)."""
        if not self.enabled:
            return
        Log = self._pb.Log
        self.log.write_protobuf("/session/log", Log(timestamp=self._stamp(t), level=Log.Level.Value(level),
                                                    message=message, name=name, file="", line=0), t)

    def instructor(self, t: float, joints: Mapping[str, Any], truth: bool = False) -> None:
        """The skeleton of one instructor frame: bones as lines, the head as a sphere."""
        if not self.enabled:
            return
        from ...robot import scene

        bones = [(a, b) for _, a, b, _ in scene.SEGMENTS] + [
            ("neck", "shoulder_left"), ("neck", "shoulder_right"),
            ("wrist_left", "hand_tip_left"), ("wrist_right", "hand_tip_right")]
        pts: dict[str, np.ndarray] = {}
        for k, v in joints.items():
            try:
                p = np.asarray(v, float)
            except (TypeError, ValueError):
                continue
            if p.shape == (3,) and np.all(np.isfinite(p)):
                pts[k] = p
        rgba = (0.2, 0.85, 0.3, 0.8) if truth else (0.2, 0.55, 1.0, 1.0)
        up = self._update()
        e = self._entity(up, t, "instructor/truth" if truth else "instructor", lifetime=0.5)
        names = list(pts)
        index = {k: i for i, k in enumerate(names)}
        pairs = [i for a, b in bones if a in index and b in index for i in (index[a], index[b])]
        if pairs:
            self._lines(e, "LINE_LIST", [pts[k] for k in names], 0.012 if truth else 0.025, rgba, pairs)
        if "head" in pts:
            self._sphere(e, pts["head"], 2 * scene.HEAD_RADIUS * (0.9 if truth else 1.0),
                         (rgba[0], rgba[1], rgba[2], 0.35 if truth else 0.6))
        self.log.write_protobuf("/scene/instructor/truth" if truth else "/scene/instructor", up, t)

    @_guarded
    def plan(self, t: float, request, result, q, keepout=None) -> None:
        """A planner tick: keep-out spheres, the frustum at the zoom, the subject and its framing target, the horizon."""
        from ...planner.request import fov_at, fov_deg

        life = 0.5
        up = self._update()
        ko = self._entity(up, t, "keepout", lifetime=life)
        if keepout is not None:
            for name, c, r in list(keepout.spheres) + list(keepout.extra):
                self._sphere(ko, c, 2 * r, (1.0, 0.15, 0.1, 0.25))
                self._text(ko, np.asarray(c) + np.array([0.0, 0.0, r + 0.02]), name, 10.0, (1.0, 0.5, 0.4, 1.0))
        self.log.write_protobuf("/scene/keepout", up, t)

        zoom = self.zoom if self.zoom is not None else float(getattr(request, "zoom", 1.0) or 1.0)
        aspect = float(getattr(request, "aspect", None) or self.size[0] / self.size[1])
        tx = math.tan(fov_at(zoom) / 2.0)
        ty = tx / aspect
        T = self.kin.camera_pose(q)
        depth = 0.5
        up = self._update()
        if request is not None:
            s = np.asarray(request.subject, float)
            pc = T[:3, :3].T @ (s - T[:3, 3])
            if pc[2] > 0.05:
                depth = float(pc[2])
            u, v = request.image_target
            target = np.array([(2 * u - 1) * tx, (2 * v - 1) * ty, 1.0]) * depth
            tgt = self._entity(up, t, "framing_target", frame=CAMERA, lifetime=life, locked=True)
            self._lines(tgt, "LINE_STRIP", [(0, 0, 0), target], 0.006, (0.1, 1.0, 0.4, 1.0))
            self._sphere(tgt, target, 0.03, (0.1, 1.0, 0.4, 0.9))
            subj = self._entity(up, t, "subject", lifetime=life)
            self._sphere(subj, s, 0.03, (1.0, 0.9, 0.1, 1.0))
            self._sphere(subj, s, float(request.subject_size), (1.0, 0.9, 0.1, 0.15))
            self._lines(subj, "LINE_STRIP", [T[:3, 3], s], 0.004, (1.0, 0.9, 0.1, 0.8))
            self._text(subj, s + np.array([0.0, 0.0, 0.05 + request.subject_size / 2]),
                       f"{request.shot} ({request.movement})", 12.0, (1.0, 0.95, 0.5, 1.0))
        fr = self._entity(up, t, "frustum", frame=CAMERA, lifetime=life, locked=True)
        corners = [(sx * tx * depth, sy * ty * depth, depth) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
        self._lines(fr, "LINE_LIST", [(0, 0, 0), *corners], 0.004, (0.3, 0.7, 1.0, 1.0),
                    [0, 1, 0, 2, 0, 3, 0, 4, 1, 2, 2, 3, 3, 4, 4, 1])
        self._text(fr, (0.0, -ty * depth - 0.03, depth), f"zoom {zoom:.2f}x, fov {fov_deg(zoom):.0f} deg",
                   10.0, (0.6, 0.85, 1.0, 1.0))
        self.log.write_protobuf("/scene/camera", up, t)

        up = self._update()
        path = self._entity(up, t, "horizon", lifetime=life)
        traj = None if result is None else getattr(result, "trajectory", None)
        if traj is not None and len(traj) > 1 and np.all(np.isfinite(traj)):
            pos, axis = self._camera_path(np.asarray(traj, float))
            self._lines(path, "LINE_STRIP", pos, 0.006, (1.0, 0.4, 0.9, 1.0))
            ticks = np.stack([pos, pos + 0.04 * axis], axis=1).reshape(-1, 3)  # the optical axis at each step
            self._lines(path, "LINE_LIST", ticks, 0.003, (1.0, 0.6, 0.95, 0.8))
        self.log.write_protobuf("/scene/plan", up, t)

    def _camera_path(self, traj: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Camera positions and optical axes along a joint trajectory (FK of the camera frame only)."""
        import pinocchio as pin

        kin = self.kin
        pos, axis = np.empty((len(traj), 3)), np.empty((len(traj), 3))
        for i, q in enumerate(traj):
            pin.forwardKinematics(kin.model, kin.data, q)
            M = pin.updateFramePlacement(kin.model, kin.data, kin.camera_frame)
            pos[i], axis[i] = M.translation, M.rotation[:, 2]
        return pos, axis

    # ------------------------------------------------------------------ pictures
    def image_spec(self, index: int, fps: float) -> tuple[int, int, int] | None:
        """``(width, height, JPEG quality)`` when video frame ``index`` (at ``fps``) goes into the log, else None."""
        if not self.enabled or self.options.image_fps <= 0:
            return None
        every = max(1, int(round(fps / self.options.image_fps)))
        if index % every:
            return None
        w = min(int(self.options.image_width), self.size[0])
        h = max(2, int(round(w * self.size[1] / self.size[0] / 2)) * 2)
        return w, h, int(self.options.image_quality)

    @_guarded
    def image(self, t: float, jpeg: bytes, zoom: float, size: tuple[int, int]) -> None:
        """One robot-camera frame: ``foxglove.CompressedImage`` and its ``foxglove.CameraCalibration``."""
        if not jpeg:
            return
        from ...planner.request import fov_at

        pb = self._pb
        stamp = self._stamp(t)
        self.log.write_protobuf("/camera/image", pb.CompressedImage(timestamp=stamp, frame_id=CAMERA, data=jpeg,
                                                                       format="jpeg"), t)
        w, h = int(size[0]), int(size[1])
        K = pinhole_k(w, h, fov_at(zoom))
        P = [K[0], 0.0, K[2], 0.0, 0.0, K[4], K[5], 0.0, 0.0, 0.0, 1.0, 0.0]
        self.log.write_protobuf("/camera/calibration", pb.CameraCalibration(
            timestamp=stamp, frame_id=CAMERA, width=w, height=h, distortion_model="plumb_bob", D=[0.0] * 5, K=K,
            R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], P=P), t)
