"""Video frames rendered beside the control loop, in a second process.

Rendering a 640x360 PyBullet frame costs tens of milliseconds on a CPU renderer, more than
all of the control loop's work for the same 1/15 s of session time.  :class:`RenderWorker`
keeps its own simulated workcell in a child process: the session sends each frame's joint
positions, instructor pose, field of view and overlay info, and the worker renders and
encodes ``video.mp4`` (and ``video_overlay.mp4``) while the loop goes on.  Frames are the
same as rendering in-process; the queue is bounded, so a slow renderer slows the session
instead of filling memory::

    rw = RenderWorker(out_dir, fps=15, size=(640, 360), overlay=True)
    rw.submit(index, t, q, truth_state, fov_deg, info, want_jpeg=False, log_jpeg=(320, 180, 60))
    rw.poll_jpegs()        # [(index, jpeg bytes)] for the monitor
    rw.poll_log_jpegs()    # [(index, jpeg bytes)] asked for with log_jpeg=(width, height, quality)
    rw.close()             # -> number of frames written
"""

from __future__ import annotations

import os
import secrets
import subprocess
import sys
import tempfile
from multiprocessing.connection import Client, Listener
from pathlib import Path


def encode_jpeg(img, size: tuple[int, int] | None = None, quality: int = 70) -> bytes | None:
    """JPEG bytes of an RGB ``img``, first resized to ``size`` (width, height) when given; None on failure."""
    import cv2
    import numpy as np

    img = np.ascontiguousarray(img, np.uint8)
    if size is not None and (img.shape[1], img.shape[0]) != tuple(size):
        img = cv2.resize(img, tuple(int(v) for v in size), interpolation=cv2.INTER_AREA)
    ok, jpg = cv2.imencode(".jpg", cv2.cvtColor(img, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    return jpg.tobytes() if ok else None


def _serve(address: str, authkey: bytes) -> None:
    """The child: one simulated workcell that renders and encodes every frame it is sent."""
    import numpy as np

    from ...cues.state import InstructorState
    from ...robot.pybullet_backend import PyBulletBackend
    from .video import VideoRecorder, draw_overlay

    conn = Client(address, authkey=authkey)
    out_dir, fps, size, overlay, scene = conn.recv()
    frames = 0
    try:
        backend = PyBulletBackend(render_size=tuple(size), scene=scene)  # the scenario's props, as in process
        rec = VideoRecorder(Path(out_dir) / "video.mp4", fps=fps, size=tuple(size), fill_gaps=True)
        over = VideoRecorder(Path(out_dir) / "video_overlay.mp4", fps=fps, size=tuple(size), fill_gaps=True) \
            if overlay else None
        conn.send(("ready", backend.renderer))
        while True:
            job = conn.recv()
            if job is None:
                break
            if job[0] == "pad":  # the take ended on dropped frames: their slots repeat the last picture
                rec.pad_to(job[1])
                if over is not None:
                    over.pad_to(job[1])
                continue
            index, t, q, truth, fov, info, want_jpeg, log_jpeg = job
            jpeg = small = None
            try:
                backend.start(np.asarray(q, float))
                if truth is not None:
                    backend.set_instructor(InstructorState.from_dict(truth))
                img = backend.render(fov_deg=fov, width=size[0], height=size[1])
            except Exception as err:  # a bad frame is black, the video goes on
                conn.send(("error", f"{type(err).__name__}: {err}"))
                img = None
            if img is None:
                img = np.zeros((size[1], size[0], 3), np.uint8)
            rec.write(img, t)
            if over is not None:
                over.write(draw_overlay(img, info), t)
            if want_jpeg:  # the bare picture: the monitor page draws its own live widgets over it
                jpeg = encode_jpeg(img)
            if log_jpeg is not None:  # a small copy for the log's foxglove.CompressedImage channel
                small = encode_jpeg(img, size=log_jpeg[:2], quality=log_jpeg[2])
            frames += 1
            conn.send(("frame", index, jpeg, small))
        frames = rec.frames  # with the fillers for frames the session skipped
        rec.close()
        if over is not None:
            over.close()
        backend.close()
    except Exception as err:
        conn.send(("error", f"{type(err).__name__}: {err}"))
    import resource

    conn.send(("done", frames, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0))
    conn.close()


class RenderWorker:
    def __init__(self, out_dir, fps: float, size=(640, 360), overlay: bool = True, depth: int = 8,
                 start_timeout: float = 60.0, scene=None):
        self.errors: list[str] = []
        self._jpegs: list[tuple[int, bytes]] = []
        self._log_jpegs: list[tuple[int, bytes]] = []
        self.frames = 0
        self.peak_rss_mb: float | None = None
        self.depth = depth
        self._outstanding = 0
        self._done = False
        self._tmp = tempfile.TemporaryDirectory(prefix="stargazer-render-")
        address = os.path.join(self._tmp.name, "sock")
        authkey = secrets.token_bytes(16)
        listener = Listener(address, family="AF_UNIX", authkey=authkey)
        env = dict(os.environ, STARGAZER_RENDER_KEY=authkey.hex())
        # a fresh interpreter (not fork: the parent may hold a GL context), quiet on stdout
        self.proc = subprocess.Popen([sys.executable, "-m", "stargazer.session.outputs.render", address], env=env,
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL)
        try:
            sock = getattr(getattr(listener, "_listener", None), "_socket", None)
            if sock is not None:
                sock.settimeout(start_timeout)
            self._conn = listener.accept()
        except Exception as err:
            self.proc.kill()
            raise RuntimeError(f"render worker did not start: {err}") from None
        finally:
            listener.close()
        self._conn.send((str(out_dir), float(fps), tuple(size), bool(overlay), scene))
        msg = self._recv(start_timeout)
        if msg is None or msg[0] != "ready":
            self.proc.kill()
            raise RuntimeError(f"render worker failed to start: {msg}")
        self.renderer = msg[1]

    def _recv(self, timeout: float | None):
        if timeout is not None and not self._conn.poll(timeout):
            return None
        try:
            return self._conn.recv()
        except (EOFError, OSError):
            return None

    def _handle(self, msg) -> None:
        if msg is None:
            return
        if msg[0] == "frame":
            self._outstanding -= 1
            if msg[2] is not None:
                self._jpegs.append((msg[1], msg[2]))
            if len(msg) > 3 and msg[3] is not None:
                self._log_jpegs.append((msg[1], msg[3]))
        elif msg[0] == "error":
            self.errors.append(msg[1])
        elif msg[0] == "done":
            self.frames = msg[1]
            self.peak_rss_mb = msg[2] if len(msg) > 2 else None
            self._done = True

    def _drain(self) -> None:
        """Handle every answer already waiting (none once the worker is closed)."""
        while not self._conn.closed and self._conn.poll(0):
            self._handle(self._recv(0))

    def submit(self, index: int, t: float, q, truth: dict | None, fov_deg: float, info: dict,
               want_jpeg: bool = False, log_jpeg: tuple[int, int, int] | None = None) -> None:
        if self.proc.poll() is not None:
            raise RuntimeError("render worker died")
        self._drain()
        while self._outstanding >= self.depth:  # bounded: a slow renderer slows the session
            msg = self._recv(30.0)
            if msg is None:
                raise RuntimeError("render worker stopped answering")
            self._handle(msg)
        self._conn.send((index, t, [float(x) for x in q], truth, float(fov_deg), dict(info), bool(want_jpeg),
                         None if log_jpeg is None else tuple(int(v) for v in log_jpeg)))
        self._outstanding += 1

    def busy(self) -> bool:
        """True while as many frames as the queue holds are still being rendered (a submit would wait)."""
        self._drain()
        return self._outstanding >= self.depth

    def poll_jpegs(self) -> list[tuple[int, bytes]]:
        self._drain()
        out, self._jpegs = self._jpegs, []
        return out

    def poll_log_jpegs(self) -> list[tuple[int, bytes]]:
        """The small JPEGs asked for with ``submit(..., log_jpeg=...)`` that came back since the last call."""
        self._drain()
        out, self._log_jpegs = self._log_jpegs, []
        return out

    def close(self, timeout: float = 600.0, t_end: float | None = None) -> int:
        """Finish the queued frames (padded to ``t_end``'s slots) and close the videos; the frames written."""
        try:
            if self.proc.poll() is None:
                if t_end is not None:
                    self._conn.send(("pad", float(t_end)))
                self._conn.send(None)
                while not self._done:
                    msg = self._recv(timeout)
                    if msg is None:
                        break
                    self._handle(msg)
            self.proc.wait(timeout=10)
        except Exception:
            pass
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait()
            try:
                self._conn.close()
            except Exception:
                pass
            self._tmp.cleanup()
        return self.frames


if __name__ == "__main__":
    _serve(sys.argv[1], bytes.fromhex(os.environ["STARGAZER_RENDER_KEY"]))
