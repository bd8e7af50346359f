"""PyBullet simulation backend: the Panda, the workbench with props, and the instructor avatar.

Kinematic (``command`` sets joint states), DIRECT mode, rendered with the EGL plugin when
it loads and TinyRenderer otherwise::

    from stargazer.robot.pybullet_backend import PyBulletBackend

    with PyBulletBackend() as sim:               # render_size=(640, 360), egl=True
        sim.start(NEUTRAL_Q)
        sim.command(q, dq)                       # one 1 kHz sample from the smoother
        sim.set_instructor(state)                # pose the avatar (missing joints keep their pose)
        image = sim.render(fov_deg=60)           # 360x640x3 uint8 from the camera frame
        sim.renderer                             # "egl" or "tiny"
        sim.project(point, fov_deg=60)           # pixel (u, v) of a world point, or None if behind

The camera is the kinematics' camera frame (OpenCV axes: z forward, x right, y down) placed on
PyBullet's own ``panda_link8``; ``fov_deg`` is the horizontal field of view.
"""

from __future__ import annotations

import math
import os
import pkgutil
import tempfile

import numpy as np

from stargazer.cues.state import InstructorState

from . import scene
from . import scene as scene_mod
from .backend import BackendError, JointState
from .kinematics import ARM_JOINTS, NEUTRAL_Q, PandaKinematics, default_kinematics, panda_urdf_text
from .limits_check import SafetyGate

_CV_TO_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def _quat_from_matrix(R: np.ndarray) -> list[float]:
    """(x, y, z, w) quaternion of a rotation matrix."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_quat().tolist()


def _quat_z_to(d: np.ndarray) -> list[float]:
    """Quaternion turning +z onto unit vector ``d`` (shortest arc)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, d))
    if c < -0.999999:
        return [1.0, 0.0, 0.0, 0.0]
    axis = np.cross(z, d)
    w = 1.0 + c
    q = np.array([axis[0], axis[1], axis[2], w])
    return (q / np.linalg.norm(q)).tolist()


def _matrix_from_pose(pos, orn, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = np.asarray(p.getMatrixFromQuaternion(orn)).reshape(3, 3)
    T[:3, 3] = pos
    return T


class PyBulletBackend:
    """The simulated workcell as a :class:`~stargazer.robot.backend.Backend`."""

    name = "pybullet"

    def __init__(self, render_size: tuple[int, int] = (640, 360), egl: bool = True, kin: PandaKinematics | None = None,
                 near: float = 0.02, far: float = 10.0, dt: float = 0.001, scene: "scene_mod.Scene | None" = None):
        import pybullet as p

        #: the props drawn on the bench (a scenario's ``Scenario.scene``; default the fixed set)
        self.scene = scene if scene is not None else scene_mod.DEFAULT_SCENE

        self._p = p
        self.kin = kin or default_kinematics()
        self.render_size = (int(render_size[0]), int(render_size[1]))
        self.near, self.far, self.dt = near, far, dt
        self._gate = SafetyGate(self.kin.limits)
        self._cid = p.connect(p.DIRECT)
        if self._cid < 0:
            raise BackendError("could not start PyBullet")
        self.renderer = "tiny"
        self._egl_plugin = -1
        if egl and not os.environ.get("STARGAZER_NO_EGL"):
            loader = pkgutil.get_loader("eglRenderer")
            if loader is not None:
                pid = p.loadPlugin(loader.get_filename(), "_eglRendererPlugin", physicsClientId=self._cid)
                if pid >= 0:
                    self._egl_plugin = pid
                    self.renderer = "egl"
        self._urdf_dir = tempfile.TemporaryDirectory(prefix="stargazer-panda-")
        urdf = os.path.join(self._urdf_dir.name, "panda.urdf")
        with open(urdf, "w") as f:
            f.write(panda_urdf_text(absolute_meshes=True))
        p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 0, physicsClientId=self._cid) if self.renderer == "egl" else None
        self.robot = p.loadURDF(urdf, [0, 0, 0], [0, 0, 0, 1], useFixedBase=True,
                                flags=p.URDF_USE_MATERIAL_COLORS_FROM_MTL, physicsClientId=self._cid)
        self._links: dict[str, int] = {p.getBodyInfo(self.robot, physicsClientId=self._cid)[0].decode(): -1}
        self._joint_index: dict[str, int] = {}
        for j in range(p.getNumJoints(self.robot, physicsClientId=self._cid)):
            info = p.getJointInfo(self.robot, j, physicsClientId=self._cid)
            self._joint_index[info[1].decode()] = j
            self._links[info[12].decode()] = j
        missing = [n for n in ARM_JOINTS if n not in self._joint_index]
        if missing:
            raise BackendError(f"the Panda URDF lacks joints {missing}")
        self._arm = [self._joint_index[n] for n in ARM_JOINTS]
        for n in ("panda_finger_joint1", "panda_finger_joint2"):
            if n in self._joint_index:
                p.resetJointState(self.robot, self._joint_index[n], 0.02, physicsClientId=self._cid)
        self._mount = self.kin.mount.transform().homogeneous
        self._build_workcell()
        self._avatar: dict[str, tuple[int, float]] = {}  # part -> (body id, length)
        self._pose: dict[str, np.ndarray] = {k: v.copy() for k, v in scene_mod.DEFAULT_POSE.items()}
        self._draw_avatar()
        if self.renderer == "egl":
            p.configureDebugVisualizer(p.COV_ENABLE_RENDERING, 1, physicsClientId=self._cid)
        self._t = 0.0
        self._set(NEUTRAL_Q, np.zeros(7))
        self._running = False

    # -- Backend -------------------------------------------------------------------------
    def start(self, q0) -> None:
        """Teleport the arm to ``q0`` (it must be inside the position limits)."""
        q0 = np.asarray(q0, float)
        reason = self._gate.check(q0, np.zeros(7))
        if reason:
            raise BackendError(f"start configuration rejected: {reason}")
        self._set(q0, np.zeros(7))
        self._t = 0.0
        self._running = True

    def command(self, q, dq) -> None:
        """One 1 kHz sample; outside the arm's limits it raises :class:`BackendError` and is not applied."""
        q = np.asarray(q, float)
        dq = np.asarray(dq, float)
        reason = self._gate.check(q, dq)
        if reason:
            raise BackendError(f"command rejected: {reason}")
        # kinematic simulation: the pose is applied when something looks at it (state, poses,
        # render), so streaming 1 kHz samples costs no PyBullet calls in between
        self._pending = (q, dq)
        self._t += self.dt

    def state(self) -> JointState:
        self._flush()
        p = self._p
        js = p.getJointStates(self.robot, self._arm, physicsClientId=self._cid)
        return JointState(self._t, np.array([s[0] for s in js]), np.array([s[1] for s in js]))

    def recover(self) -> None:
        """Nothing to recover: the simulated arm never faults on its own."""

    def stop(self) -> None:
        """Hold the current configuration (the simulation keeps running for rendering)."""
        self._set(self.state().q, np.zeros(7))
        self._running = False

    def close(self) -> None:
        if self._cid is not None and self._cid >= 0:
            try:
                if self._egl_plugin >= 0:
                    self._p.unloadPlugin(self._egl_plugin, physicsClientId=self._cid)
                self._p.disconnect(physicsClientId=self._cid)
            except Exception:  # already gone
                pass
            self._cid = None
            self._urdf_dir.cleanup()

    def __enter__(self) -> "PyBulletBackend":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass

    # -- poses ---------------------------------------------------------------------------
    def link_pose(self, link: str) -> np.ndarray:
        """4x4 world pose of a URDF link as PyBullet computes it."""
        p = self._p
        if link not in self._links:
            raise KeyError(f"unknown link '{link}' (known: {', '.join(self._links)})")
        idx = self._links[link]
        self._flush()
        if idx < 0:
            pos, orn = p.getBasePositionAndOrientation(self.robot, physicsClientId=self._cid)
        else:
            ls = p.getLinkState(self.robot, idx, computeForwardKinematics=True, physicsClientId=self._cid)
            pos, orn = ls[4], ls[5]
        return _matrix_from_pose(pos, orn, p)

    def camera_pose(self) -> np.ndarray:
        """4x4 world <- camera (OpenCV axes), from PyBullet's ``panda_link8`` and the camera mount."""
        return self.link_pose("panda_link8") @ self._mount

    # -- rendering -----------------------------------------------------------------------
    def _size(self, width, height) -> tuple[int, int]:
        return int(width or self.render_size[0]), int(height or self.render_size[1])

    def intrinsics(self, fov_deg: float = 60.0, width: int | None = None, height: int | None = None) -> np.ndarray:
        """3x3 pinhole matrix of the rendered image (horizontal ``fov_deg``, square pixels)."""
        w, h = self._size(width, height)
        f = (w / 2) / math.tan(math.radians(fov_deg) / 2)
        return np.array([[f, 0, w / 2], [0, f, h / 2], [0, 0, 1.0]])

    def project(self, point, fov_deg: float = 60.0, width: int | None = None, height: int | None = None):
        """Pixel (u, v) where a world point appears in :meth:`render`, or ``None`` if behind the camera."""
        T = self.camera_pose()
        pc = np.linalg.inv(T) @ np.append(np.asarray(point, float), 1.0)
        if pc[2] <= 1e-6:
            return None
        uvw = self.intrinsics(fov_deg, width, height) @ pc[:3]
        return uvw[:2] / uvw[2]

    def render(self, fov_deg: float = 60.0, width: int | None = None, height: int | None = None,
               pose: np.ndarray | None = None) -> np.ndarray:
        """HxWx3 uint8 image from the camera frame with horizontal field of view ``fov_deg``;
        ``pose`` (4x4 world <- camera, OpenCV axes) renders from another camera instead."""
        p = self._p
        w, h = self._size(width, height)
        if not (0.5 < fov_deg < 179):
            raise ValueError(f"fov_deg must be in (0.5, 179), got {fov_deg}")
        T_gl = (self.camera_pose() if pose is None else np.asarray(pose, float)) @ _CV_TO_GL
        view = np.linalg.inv(T_gl).T.reshape(-1).tolist()  # column-major
        vfov = math.degrees(2 * math.atan(math.tan(math.radians(fov_deg) / 2) * h / w))
        proj = p.computeProjectionMatrixFOV(vfov, w / h, self.near, self.far)
        renderer = p.ER_BULLET_HARDWARE_OPENGL if self.renderer == "egl" else p.ER_TINY_RENDERER
        _, _, rgba, _, _ = p.getCameraImage(
            w, h, view, proj, renderer=renderer, shadow=0, lightDirection=[-0.4, 0.3, 1.0],
            flags=p.ER_NO_SEGMENTATION_MASK, physicsClientId=self._cid,
        )
        return np.asarray(rgba, np.uint8).reshape(h, w, 4)[:, :, :3].copy()

    def add_picture(self, image: np.ndarray, size: tuple[float, float], pose: np.ndarray) -> int:
        """Show an image (HxW or HxWx3 uint8) on a flat ``size`` (width, height) m quad; the body id.

        The quad's centre and axes are the 4x4 world ``pose``: the picture faces its +z, its
        columns run along +x and its rows along -y (upright when seen from above with y up).
        """
        import cv2

        p = self._p
        n = self._pictures = getattr(self, "_pictures", 0) + 1
        d = self._urdf_dir.name
        img = np.asarray(image, np.uint8)
        cv2.imwrite(os.path.join(d, f"picture{n}.png"), img if img.ndim == 2 else img[:, :, ::-1])
        with open(os.path.join(d, f"picture{n}.mtl"), "w") as f:
            f.write(f"newmtl picture\nKa 1 1 1\nKd 1 1 1\nmap_Kd picture{n}.png\n")
        # a grid of small triangles: the renderer's texture interpolation bends straight lines
        # across a large triangle seen at a grazing angle
        nu, nv = max(1, int(np.ceil(img.shape[1] / 32))), max(1, int(np.ceil(img.shape[0] / 32)))
        lines = [f"mtllib picture{n}.mtl"]
        for j in range(nv + 1):
            for i in range(nu + 1):
                u, v = i / nu, j / nv
                lines += [f"v {(u - 0.5) * size[0]:.6f} {(v - 0.5) * size[1]:.6f} 0", f"vt {u:.6f} {v:.6f}"]
        lines.append("usemtl picture")
        for j in range(nv):
            for i in range(nu):
                a = j * (nu + 1) + i + 1
                b, c, e = a + 1, a + nu + 2, a + nu + 1
                lines += [f"f {a}/{a} {b}/{b} {c}/{c}", f"f {a}/{a} {c}/{c} {e}/{e}"]
        with open(os.path.join(d, f"picture{n}.obj"), "w") as f:
            f.write("\n".join(lines) + "\n")
        vs = p.createVisualShape(p.GEOM_MESH, fileName=os.path.join(d, f"picture{n}.obj"), physicsClientId=self._cid)
        T = np.asarray(pose, float)
        return p.createMultiBody(0, -1, vs, T[:3, 3].tolist(), _quat_from_matrix(T[:3, :3]), physicsClientId=self._cid)

    # -- instructor ----------------------------------------------------------------------
    def set_instructor(self, state: InstructorState | None) -> None:
        """Pose the avatar; joints absent from ``state`` keep their last pose.  Non-finite joints are ignored."""
        if state is None:
            return
        for name, v in state.joints.items():
            v = np.asarray(v, float)
            if name in self._pose and v.shape == (3,) and np.all(np.isfinite(v)):
                self._pose[name] = v.copy()
        self._draw_avatar()

    @property
    def instructor_pose(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._pose.items()}

    # -- internals -----------------------------------------------------------------------
    def _flush(self) -> None:
        pending = getattr(self, "_pending", None)
        if pending is not None:
            self._pending = None
            self._set(*pending)

    def _set(self, q: np.ndarray, dq: np.ndarray) -> None:
        self._pending = None
        p = self._p
        for j, qi, dqi in zip(self._arm, q, dq):
            p.resetJointState(self.robot, j, float(qi), float(dqi), physicsClientId=self._cid)

    def _body(self, shape: int, size: dict, rgba, pos, orn=(0, 0, 0, 1)) -> int:
        p = self._p
        vs = p.createVisualShape(shape, rgbaColor=list(rgba), physicsClientId=self._cid, **size)
        return p.createMultiBody(0, -1, vs, list(pos), list(orn), physicsClientId=self._cid)

    def _build_workcell(self) -> None:
        p = self._p
        t = scene.TABLE
        hx, hy = t.size[0] / 2, t.size[1] / 2
        top = t.center[2]
        self._body(p.GEOM_BOX, {"halfExtents": [hx, hy, t.thickness / 2]}, (0.78, 0.68, 0.55, 1),
                   [t.center[0], t.center[1], top - t.thickness / 2])
        for sx in (-1, 1):
            for sy in (-1, 1):
                self._body(p.GEOM_BOX, {"halfExtents": [0.025, 0.025, t.leg_height / 2]}, (0.35, 0.3, 0.25, 1),
                           [t.center[0] + sx * (hx - 0.05), t.center[1] + sy * (hy - 0.05), top - t.thickness - t.leg_height / 2])
        floor_z = top - t.thickness - t.leg_height
        self._body(p.GEOM_BOX, {"halfExtents": [3.0, 3.0, 0.01]}, (0.55, 0.55, 0.58, 1), [1.0, 0.0, floor_z - 0.01])
        self._body(p.GEOM_BOX, {"halfExtents": [0.01, 3.0, 1.5]}, (0.85, 0.87, 0.9, 1), [2.4, 0.0, floor_z + 1.5])
        self._body(p.GEOM_CYLINDER, {"radius": 0.12, "length": -floor_z}, (0.2, 0.2, 0.22, 1), [0, 0, floor_z / 2 - 0.001])
        self.props: dict[str, int] = {}
        for name, prop in self.scene.props.items():
            if prop.shape == "box":
                size = {"halfExtents": list(prop.size)}
                shape = p.GEOM_BOX
            elif prop.shape == "sphere":
                size = {"radius": prop.size[0]}
                shape = p.GEOM_SPHERE
            else:
                size = {"radius": prop.size[0], "length": 2 * prop.size[1]}
                shape = p.GEOM_CYLINDER
            self.props[name] = self._body(shape, size, prop.rgba, prop.center)

    def _place(self, part: str, shape: int, size: dict, length: float, rgba, pos, orn) -> None:
        p = self._p
        have = self._avatar.get(part)
        if have is not None and abs(have[1] - length) > 0.01:
            p.removeBody(have[0], physicsClientId=self._cid)
            have = None
        if have is None:
            have = (self._body(shape, size, rgba, pos, orn), length)
            self._avatar[part] = have
        else:
            p.resetBasePositionAndOrientation(have[0], list(pos), list(orn), physicsClientId=self._cid)

    def _capsule(self, part: str, a: np.ndarray, b: np.ndarray, radius: float, rgba) -> None:
        d = b - a
        L = float(np.linalg.norm(d))
        if L < 1e-4:
            d, L = np.array([0.0, 0.0, 1.0]), 1e-3
        L = round(L, 3)
        self._place(part, self._p.GEOM_CAPSULE, {"radius": radius, "length": L}, L, rgba,
                    (a + b) / 2, _quat_z_to(d / np.linalg.norm(d)))

    def _draw_avatar(self) -> None:
        p, P = self._p, self._pose
        self._place("head", p.GEOM_SPHERE, {"radius": scene.HEAD_RADIUS}, 0.0, scene.SKIN, P["head"], (0, 0, 0, 1))
        for name, a, b, r in scene.SEGMENTS:
            self._capsule(name, P[a], P[b], r, scene.SHIRT if "torso" in name or "upper" in name else scene.SKIN)
        for side in ("left", "right"):
            wrist, tip, elbow = P[f"wrist_{side}"], P[f"hand_tip_{side}"], P[f"elbow_{side}"]
            d = tip - wrist
            if np.linalg.norm(d) < 1e-3:
                d = wrist - elbow
            n = float(np.linalg.norm(d))
            u = d / n if n > 1e-6 else np.array([-1.0, 0.0, 0.0])
            # palm: box whose x runs along the hand, kept level across (z from world up)
            side_ax = np.cross([0.0, 0.0, 1.0], u)
            if np.linalg.norm(side_ax) < 1e-6:
                side_ax = np.array([0.0, 1.0, 0.0])
            side_ax /= np.linalg.norm(side_ax)
            R = np.column_stack([u, side_ax, np.cross(u, side_ax)])
            palm_len = 2 * scene.PALM_HALF[0]
            palm_c = wrist + u * scene.PALM_HALF[0]
            self._place(f"palm_{side}", p.GEOM_BOX, {"halfExtents": list(scene.PALM_HALF)}, 0.0, scene.SKIN,
                        palm_c, _quat_from_matrix(R))
            finger_from = wrist + u * min(palm_len, 0.8 * n)
            self._capsule(f"index_{side}", finger_from, wrist + u * max(n, palm_len + 0.01), scene.FINGER_RADIUS, scene.SKIN)
