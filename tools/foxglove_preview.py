"""Draw a take's foxglove.* scene at one moment from session.mcap alone, as a check of what Foxglove shows.

Resolves every entity through the /tf tree (frame-locked entities in their link or camera frame),
as Foxglove's 3D panel does, and draws the lines, spheres, cubes and cylinders' centres with
matplotlib from two views, beside the logged camera picture::

    python tools/foxglove_preview.py out/session.mcap --t 6.0 --out preview.png
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def _T(tf) -> np.ndarray:
    import pinocchio as pin

    r, p = tf.rotation, tf.translation
    M = np.eye(4)
    M[:3, :3] = pin.Quaternion(r.w, r.x, r.y, r.z).matrix()
    M[:3, 3] = [p.x, p.y, p.z]
    return M


def _pose(pose) -> np.ndarray:
    import pinocchio as pin

    o, p = pose.orientation, pose.position
    M = np.eye(4)
    M[:3, :3] = pin.Quaternion(o.w or 1.0 if not (o.x or o.y or o.z) else o.w, o.x, o.y, o.z).matrix()
    M[:3, 3] = [p.x, p.y, p.z]
    return M


def scene_at(path, t: float):
    """The latest message per topic at session time ``t`` and the /tf world poses of every frame."""
    from stargazer.session.outputs.foxglove import read_foxglove

    latest, t0 = {}, None
    for topic, stamp, msg in read_foxglove(path):
        t0 = stamp if t0 is None else t0
        if (stamp - t0) / 1e9 <= t + 1e-6:
            latest[topic] = msg
    parents = {tf.child_frame_id: tf for tf in latest["/tf"].transforms}
    world = {"base": np.eye(4)}

    def resolve(name):
        if name not in world:
            tf = parents[name]
            world[name] = resolve(tf.parent_frame_id) @ _T(tf)
        return world[name]

    for name in parents:
        resolve(name)
    return latest, world


def main(argv=None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import cv2
    import matplotlib.pyplot as plt

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("log")
    ap.add_argument("--t", type=float, default=5.0, help="session time (s)")
    ap.add_argument("--out", default="foxglove-preview.png")
    args = ap.parse_args(argv)
    latest, world = scene_at(args.log, args.t)
    fig = plt.figure(figsize=(15, 5))
    views = [fig.add_subplot(1, 3, 1, projection="3d"), fig.add_subplot(1, 3, 2, projection="3d")]
    for topic, msg in latest.items():
        if not topic.startswith("/scene/"):
            continue
        for e in msg.entities:
            W = world[e.frame_id]
            pts = lambda ps: (W @ np.c_[np.array([[p.x, p.y, p.z] for p in ps]), np.ones(len(ps))].T).T[:, :3]
            for line in e.lines:
                P = pts(line.points)
                c = (line.color.r, line.color.g, line.color.b)
                if line.type == 2:  # LINE_LIST
                    idx = list(line.indices) or list(range(len(P)))
                    segs = [(P[a], P[b]) for a, b in zip(idx[::2], idx[1::2])]
                else:
                    segs = list(zip(P[:-1], P[1:]))
                for ax in views:
                    for a, b in segs:
                        ax.plot(*np.c_[a, b], color=c, lw=1.5)
            for kind, marker in (("spheres", "o"), ("cubes", "s"), ("cylinders", "^")):
                for prim in getattr(e, kind):
                    p = (W @ _pose(prim.pose))[:3, 3]
                    c = (prim.color.r, prim.color.g, prim.color.b, max(prim.color.a, 0.3))
                    for ax in views:
                        ax.scatter(*p, color=c, marker=marker, s=max(8, 400 * prim.size.x))
    for ax, (elev, azim, title) in zip(views, ((25, -150, "from behind the robot"), (89, -90, "from above"))):
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlim(-0.3, 2.0), ax.set_ylim(-0.9, 0.9), ax.set_zlim(-0.8, 1.0)
        ax.set_box_aspect((2.3, 1.8, 1.8))
        ax.set_title(f"{title}, t = {args.t:g} s")
    img_ax = fig.add_subplot(1, 3, 3)
    if "/camera/image" in latest:
        img = cv2.imdecode(np.frombuffer(latest["/camera/image"].data, np.uint8), cv2.IMREAD_COLOR)
        img_ax.imshow(img[:, :, ::-1])
        img_ax.set_title("/camera/image")
    img_ax.axis("off")
    fig.tight_layout()
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}: {', '.join(sorted(latest))}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
