"""The director: a behaviour tree that turns cues into the active shot's camera request.

Input, update, output (the Ruckig pattern)::

    director = Director.load("trees/stargazer.yaml", ShotLibrary.load())
    out = director.tick(cues, PlannerFeedback(status="ok", infeasible=False))
    out.shot, out.kind, out.modifiers        # "object", "object", Modifiers(framing="tight")
    out.request                              # CameraRequest for the planner (None: nothing to frame)
    out.cue                                  # the cue that changed something this tick, or None
    out.snapshot.to_dict()                   # {"t", "statuses": {node: status}, "blackboard_changes"}

Shot leaves *propose*; the director decides.  A proposed shot replaces the active one once
the active shot's ``min_dwell`` has passed, or at once when the shot node says
``preempt: true`` (explicit cues).  ``hold``/``widen`` leaves keep framing the last subject
(widened to :meth:`ShotLibrary.safe_request`), ``safe_framing`` swaps this tick's request for
the library's nearest safe framing.

Hot reload: :meth:`watch` records the tree file, the files it imports and the shot files;
:meth:`poll_reload` (call it between ticks) notices when one changed (so does a watcher thread,
every 0.1 s) and reads, parses and checks the files on a worker thread, never the tick thread;
a later ``poll_reload`` swaps the new tree in, keeping the blackboard and the cue timers.  An invalid edit keeps the running tree
and returns the problems; a reload that takes longer than ``reload_timeout_s`` (2 s) is given
up, reported, and the running tree stays::

    director.watch()
    ...                                   # the user saves the tree file
    director.poll_reload()                # None: the new files are being parsed off-thread
    director.poll_reload()                # [] once swapped in, or ["file:line:col: ..."]
    director.poll_reload(wait=5.0)        # block up to 5 s for the result (tests, tools)
"""

from __future__ import annotations

import itertools
import os
import threading
import time
import weakref
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from ..errors import Location, Problems, UserError
from .build import build_tree, dispose_tree
from .bt_xml import TAG_TYPES, to_xml
from .context import DirectorContext, PlannerFeedback
from .language import ANGLES, FRAMINGS, TreeDoc, load_tree

__all__ = ["Director", "DirectorOutput", "TickSnapshot", "PlannerFeedback", "check_tree"]

_COUNTER = itertools.count(1)


@dataclass(frozen=True)
class TickSnapshot:
    """One tick, compact enough to log every tick.

    ``statuses`` holds the nodes ticked this tick (node path -> status); nodes not listed
    were not ticked.  ``blackboard_changes`` holds the variables whose value changed
    (all of them on the first tick).
    """

    t: float
    statuses: dict[str, str] = field(default_factory=dict)
    blackboard_changes: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"t": self.t, "statuses": dict(self.statuses), "blackboard_changes": dict(self.blackboard_changes)}

    @classmethod
    def from_dict(cls, d: dict) -> "TickSnapshot":
        return cls(t=float(d["t"]), statuses=dict(d.get("statuses", {})), blackboard_changes=dict(d.get("blackboard_changes", {})))


@dataclass(frozen=True)
class DirectorOutput:
    t: float
    shot: str
    kind: str
    modifiers: Any
    request: Any
    cue: str | None
    snapshot: TickSnapshot
    #: "hold" | "widen" | "safe" when a recovery treatment changed the request, else None
    treatment: str | None = None
    #: True when the shot or a modifier changed this tick
    changed: bool = False

    @property
    def movement(self) -> str:
        return getattr(self.request, "movement", "track") if self.request is not None else "hold"


def _plain(v: Any) -> Any:
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, np.ndarray):
        return v.tolist()
    return v


def _modifier_choices(shots: Any) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Framing and angle values the library knows (falls back to the paper's two each)."""
    if hasattr(shots, "modifier_values"):
        return tuple(shots.modifier_values("framing")), tuple(shots.modifier_values("angle"))
    framings, angles = list(FRAMINGS), list(ANGLES)
    mods = getattr(shots, "modifiers", None)
    if isinstance(mods, dict):
        for name, m in mods.items():
            axis = getattr(m, "axis", None)
            if axis == "framing" and name not in framings:
                framings.append(name)
            elif axis == "angle" and name not in angles:
                angles.append(name)
    return tuple(framings), tuple(angles)


def check_tree(path: str | Path, shots: Any, problems: Problems) -> TreeDoc:
    """Parse and check a tree file against a shot library, adding every problem found."""
    framings, angles = _modifier_choices(shots)
    names = list(shots.names) if shots is not None else None
    return load_tree(path, problems, shot_names=names, framings=framings, angles=angles)


class Director:
    """Ticks a tree file's behaviour tree and owns the active shot (see module docstring)."""

    def __init__(self, tree_path: str | Path, shots: Any, shot_dirs: list[str] | None = None,
                 reload_timeout_s: float = 2.0):
        self.path = str(tree_path)
        #: a background reload still running after this many seconds is given up
        self.reload_timeout_s = float(reload_timeout_s)
        self._pending: _PendingReload | None = None
        self._reload_lock = threading.RLock()
        #: how often the watcher thread (started by :meth:`watch`) looks at the files
        self.watch_interval_s = 0.1
        self._watcher: threading.Thread | None = None
        self._watch_stop = threading.Event()
        self.shots = shots
        self.shot_dirs = shot_dirs
        self.ctx = DirectorContext()
        self.ctx.available = self._available
        self.namespace = f"/director{next(_COUNTER)}"
        self.doc: TreeDoc | None = None
        self.root: py_trees.behaviour.Behaviour | None = None
        self.shot: str | None = None
        self.shot_since = 0.0
        self.shot_dwell = 0.0
        self.shot_memory: dict = {}
        self._candidate_memory: dict[str, dict] = {}
        self._req_cache: dict[str, Any] = {}
        self._held_request: Any = None
        self._bb_prev: dict[str, Any] = {}
        self._mtimes: dict[str, float] | None = None
        self.reloads = 0
        self.last_reload_errors: list[str] = []
        self._mods: Any = None
        self._mods_key: tuple = ()
        self._fkey, self._akey = f"{self.namespace}/framing", f"{self.namespace}/angle"
        self._bb = py_trees.blackboard.Client(name=f"director{self.namespace}", namespace=self.namespace)
        for key in ("shot", "framing", "angle"):
            self._bb.register_key(key=key, access=py_trees.common.Access.WRITE)
        self._swap(self._compile(self.path))

    # ------------------------------------------------------------------ construction
    @classmethod
    def load(cls, tree_path: str | Path, shots: Any = None) -> "Director":
        """Load and check a tree file; raises UserError listing every problem."""
        dirs = None
        if shots is None:
            from ..shots.library import ShotLibrary

            shots = ShotLibrary.load()
        dirs = _shot_dirs(shots)
        return cls(tree_path, shots, dirs)

    def _check(self, path: str, shots: Any) -> tuple[TreeDoc, Any]:
        """Read, parse and check a tree file (touches no shared state: safe on any thread);
        returns the doc and its XML."""
        problems = Problems()
        doc = check_tree(path, shots, problems)
        problems.raise_if_any()
        if doc.main is None:
            raise UserError("this file defines only subtrees: it has no 'main:' to run", Location(path, 1, 1))
        return doc, to_xml(doc, with_model=False)

    def _compile(self, path: str) -> tuple[TreeDoc, Any]:
        doc, xml = self._check(path, self.shots)
        return doc, build_tree(xml, ctx=self.ctx, namespace=self.namespace)

    def _swap(self, compiled: tuple[TreeDoc, Any]) -> None:
        doc, root = compiled
        old = self.root
        self.doc, self.root, self.path = doc, root, doc.path
        storage = py_trees.blackboard.Blackboard.storage
        for key, (_t, value, _loc) in doc.blackboard.items():
            storage.setdefault(f"{self.namespace}/{key}", value)
        if not self._bb.exists("shot"):
            self._bb.shot = ""
        if not self._bb.exists("framing"):
            self._bb.framing = "normal"
        if not self._bb.exists("angle"):
            self._bb.angle = "standard"
        if old is not None:
            dispose_tree(old)

    def close(self) -> None:
        """Release the tree and this director's blackboard variables."""
        self._watch_stop.set()
        if self.root is not None:
            dispose_tree(self.root)
            self.root = None
        prefix = self.namespace + "/"
        storage = py_trees.blackboard.Blackboard.storage
        for k in [k for k in storage if k.startswith(prefix)]:
            del storage[k]
        self._bb.unregister(clear=False)

    # ------------------------------------------------------------------ ticking
    def _shot_obj(self, name: str) -> Any:
        return self.shots.get(name)

    def _shot_ctx(self, name: str) -> Any:
        from ..shots.shot import ShotContext

        if name == self.shot:
            return ShotContext(t=self.ctx.t, started_at=self.shot_since, memory=self.shot_memory)
        mem = self._candidate_memory.setdefault(name, {})
        return ShotContext(t=self.ctx.t, started_at=self.ctx.t, memory=mem)

    def _request_for(self, name: str) -> Any:
        if name in self._req_cache:
            return self._req_cache[name]
        req = self._shot_obj(name).request(self.ctx.cues, self._modifiers(), self._shot_ctx(name))
        self._req_cache[name] = req
        return req

    def _available(self, name: str) -> bool:
        return self._request_for(name) is not None

    def _modifiers(self) -> Any:
        from ..shots.shot import Modifiers

        storage = py_trees.blackboard.Blackboard.storage
        key = (storage.get(self._fkey, "normal"), storage.get(self._akey, "standard"))
        if self._mods is None or self._mods_key != key:
            self._mods, self._mods_key = Modifiers(framing=key[0], angle=key[1]), key
        return self._mods

    def tick(self, cues: Any, feedback: PlannerFeedback | None = None) -> DirectorOutput:
        """One tick: the tree runs once against ``cues``; returns the director's decision."""
        ctx = self.ctx
        ctx.begin(cues, feedback)
        self._req_cache = {}
        t = ctx.t
        assert self.root is not None
        visited = list(self.root.tick())
        cue: str | None = None
        changed = False
        # modifiers: leaves' writes, in tick order
        if ctx.modifier_writes:
            framings, angles = _modifier_choices(self.shots)
        for axis, value, node in ctx.modifier_writes:
            allowed = framings if axis == "framing" else angles
            if value not in allowed:
                node.feedback_message = f"unknown {axis} '{value}'"
                continue
            if self._bb.get(axis) != value:
                self._bb.set(axis, value)
                changed = True
                cue = cue or ctx.cause_of(node)
        if changed:
            self._req_cache = {}  # requests depend on the modifiers
        # shot
        treatment = None
        if ctx.proposal is not None:
            name, preempt, node = ctx.proposal
            if name != self.shot:
                if self.shot is None or preempt or t - self.shot_since >= self.shot_dwell - 1e-9:
                    mem = self._candidate_memory.get(name, {})
                    self.shot, self.shot_since, self.shot_memory = name, t, mem
                    dwell = node.port("dwell") if hasattr(node, "port") else None
                    if dwell is None or dwell < 0:
                        dwell = float(getattr(self._shot_obj(name), "min_dwell", 0.0))
                    self.shot_dwell = float(dwell)
                    self._candidate_memory = {}
                    self._req_cache.pop(name, None)
                    changed = True
                    cue = ctx.cause_of(node) or cue
        elif ctx.treatment is not None:
            treatment = ctx.treatment
        if self.shot is not None and self._bb.get("shot") != self.shot:
            self._bb.set("shot", self.shot)
        # request
        request = None
        if treatment is None and self.shot is not None:
            request = self._request_for(self.shot)
            if request is None:
                treatment = "hold"
        if treatment is not None:
            request = self._held_request
            if request is not None:
                request = _hold(request)
                if treatment == "widen":
                    request = self.shots.safe_request(request)
        elif request is not None:
            self._held_request = request
        if ctx.safe and request is not None:
            request = self.shots.safe_request(request)
            treatment = treatment or "safe"
        snapshot = TickSnapshot(t=t, statuses={n.name: _STATUS_VALUE[n.status] for n in visited},
                                blackboard_changes=self._blackboard_changes())
        if self.shot is None:
            shot, kind = "hold", "hold"
        else:
            shot = self.shot
            kind = getattr(self._shot_obj(shot), "kind", shot)
        if treatment in ("hold", "widen"):
            kind = treatment
        return DirectorOutput(t=t, shot=shot, kind=kind, modifiers=self._modifiers(), request=request,
                              cue=cue if changed else None, snapshot=snapshot, treatment=treatment, changed=changed)

    def _blackboard_changes(self) -> dict[str, Any]:
        prefix = self.namespace + "/"
        n = len(prefix)
        changes = {}
        current = {}
        for k, v in py_trees.blackboard.Blackboard.storage.items():
            if k.startswith(prefix) and "__const" not in k:
                rel = k[n:]
                current[rel] = v
                old = self._bb_prev.get(rel, _NOTHING)
                try:
                    same = old is not _NOTHING and bool(old == v)
                except Exception:
                    same = False
                if not same:
                    changes[rel] = _plain(v)
        self._bb_prev = current
        return changes

    # ------------------------------------------------------------------ introspection
    def blackboard(self) -> dict:
        """This director's blackboard variables (namespace stripped)."""
        prefix = self.namespace + "/"
        return {k[len(prefix):]: _plain(v) for k, v in py_trees.blackboard.Blackboard.storage.items()
                if k.startswith(prefix) and "__const" not in k}

    def tree_structure(self) -> dict:
        """``{name, path, type, label, children}`` for drawing; ``path`` keys the snapshot statuses."""
        assert self.root is not None
        return structure(self.root)

    # ------------------------------------------------------------------ hot reload
    def _watched_files(self) -> list[str]:
        files = list(self.doc.files) if self.doc else [self.path]
        files += [str(p) for p in getattr(self.shots, "paths", [])]
        for d in self.shot_dirs or []:
            p = Path(d)
            if p.is_dir():
                files += sorted(str(f) for f in p.glob("*.yaml"))
            files.append(str(p))  # the directory itself: files added or removed
        return files

    @staticmethod
    def _stat(files: list[str]) -> dict[str, float]:
        out = {}
        for f in files:
            try:
                st = os.stat(f)
                out[f] = st.st_mtime_ns + st.st_size
            except OSError:
                out[f] = -1
        return out

    def watch(self) -> None:
        """Start watching the tree, its imports and the shot files for :meth:`poll_reload`.

        A watcher thread looks at the files every ``watch_interval_s`` (0.1 s) and starts the
        off-thread parse as soon as one changed, so the result is usually ready by the next
        ``poll_reload``."""
        with self._reload_lock:
            self._mtimes = self._stat(self._watched_files())
        if self._watcher is None or not self._watcher.is_alive():
            self._watch_stop.clear()
            self._watcher = threading.Thread(target=_watch_loop, args=(weakref.ref(self), self._watch_stop),
                                             name="director-watch", daemon=True)
            self._watcher.start()

    def _check_files(self) -> None:
        """Start a reload if a watched file changed and none is in flight (any thread)."""
        if self._pending is not None or self._mtimes is None:
            return
        now = self._stat(self._watched_files())
        with self._reload_lock:
            if self._pending is not None or self._mtimes is None or now == self._mtimes:
                return
            own = set(self.doc.files if self.doc else [])
            shots_changed = any(now.get(f) != self._mtimes.get(f) for f in now if f not in own)
            self._mtimes = now
            self._pending = self._start_reload(None, shots_changed)

    def poll_reload(self, wait: float = 0.0) -> list[str] | None:
        """Reload if a watched file changed, parsing off this thread (see the module docstring).

        Returns None while nothing changed or the new files are still being parsed, [] when the
        new tree was swapped in, else the problems (the running tree stays).  ``wait`` blocks up
        to that many seconds for a reload in progress.
        """
        if self._mtimes is None:
            self.watch()
            return None
        self._check_files()
        if self._pending is None:
            return None
        return self._finish_reload(wait)

    def reload(self, path: str | Path | None = None, reload_shots: bool = False,
               wait: float | None = None) -> list[str]:
        """Rebuild from ``path`` (default: the current file); returns problems, [] on success.

        The files are parsed on a worker thread; this call waits for it up to ``wait`` seconds
        (default ``reload_timeout_s``).  On any problem, or when it takes longer, the running
        tree, shots and blackboard stay as they were.
        """
        self.request_reload(path, reload_shots)
        res = self._finish_reload(self.reload_timeout_s if wait is None else wait, give_up=True)
        return [] if res is None else res

    def request_reload(self, path: str | Path | None = None, reload_shots: bool = False) -> None:
        """Start a reload without waiting: the next :meth:`poll_reload` calls return its result
        (a reload in flight is superseded; its result is ignored)."""
        with self._reload_lock:
            self._pending = self._start_reload(path, reload_shots)

    def _start_reload(self, path: str | Path | None, reload_shots: bool) -> "_PendingReload":
        target = str(path or self.path)
        pending = _PendingReload(target, time.monotonic())
        shots, dirs = self.shots, self.shot_dirs

        def parse() -> None:
            try:
                new_shots = shots
                if reload_shots and dirs:
                    from ..shots.library import ShotLibrary

                    new_shots = ShotLibrary.load(*dirs)
                pending.result, pending.errors = (self._check(target, new_shots), new_shots), None
            except UserError as e:
                pending.result, pending.errors = None, str(e).splitlines()
            except BaseException as e:  # a reload must never stop a session
                pending.result, pending.errors = None, [f"{target}: reload failed: {type(e).__name__}: {e}"]

        def work() -> None:
            # a file that changes while it is read (an editor writing in place: truncated, then
            # written) is read again, so a half-written file is neither an error nor a second reload
            try:
                for attempt in range(5):
                    before = self._stat(self._watched_files())
                    time.sleep(0.05)  # still being written? read it once it has stood still for 50 ms
                    if self._stat(self._watched_files()) != before and attempt < 4:
                        continue
                    parse()
                    pending.stat = self._stat(self._watched_files())
                    if pending.stat == before:
                        break
            finally:
                pending.done.set()

        threading.Thread(target=work, name="director-reload", daemon=True).start()
        return pending

    def _finish_reload(self, wait: float, give_up: bool = False) -> list[str] | None:
        pending = self._pending
        assert pending is not None
        if not pending.done.wait(max(0.0, wait)):
            if not give_up and time.monotonic() - pending.started < self.reload_timeout_s:
                return None
            with self._reload_lock:
                self._pending = None  # the worker finishes on its own; its result is ignored
            self.last_reload_errors = [f"{pending.path}: reload gave up after {self.reload_timeout_s:g} s "
                                       f"(the file takes too long to read); the running tree stays"]
            return self.last_reload_errors
        with self._reload_lock:
            self._pending = None
            if self._mtimes is not None and pending.stat is not None:  # the files as they were read
                self._mtimes = {**self._mtimes, **pending.stat}
        if pending.errors is not None:
            self.last_reload_errors = pending.errors
            return self.last_reload_errors
        (doc, xml), shots = pending.result
        try:  # building touches the blackboard: it runs here, on the tick thread (~10 ms)
            old_shots, self.shots = self.shots, shots
            try:
                root = build_tree(xml, ctx=self.ctx, namespace=self.namespace)
            except BaseException:
                self.shots = old_shots
                raise
        except UserError as e:
            self.last_reload_errors = str(e).splitlines()
            return self.last_reload_errors
        except Exception as e:  # a reload must never stop a session
            self.last_reload_errors = [f"{pending.path}: reload failed: {e}"]
            return self.last_reload_errors
        self._swap((doc, root))
        if self.shot is not None and self.shot not in set(self.shots.names):
            self.shot = None
        self.reloads += 1
        self.last_reload_errors = []
        with self._reload_lock:
            if self._mtimes is not None:  # watch newly imported files; an edit made meanwhile still counts
                now = self._stat(self._watched_files())
                self._mtimes = {f: self._mtimes.get(f, v) for f, v in now.items()}
        return []


def _watch_loop(ref, stop: threading.Event) -> None:
    """The watcher thread: holds its director weakly, so an unclosed director is still freed."""
    while True:
        d = ref()
        if d is None:
            return
        interval = d.watch_interval_s
        try:
            d._check_files()
        except Exception:  # a vanished file or a half-written tree: poll_reload reports it
            pass
        del d
        if stop.wait(interval):
            return


@dataclass
class _PendingReload:
    """A reload being read and checked on a worker thread."""

    path: str
    started: float
    done: threading.Event = field(default_factory=threading.Event)
    result: Any = None
    errors: list[str] | None = None
    #: the watched files as they were when they were last read (size + mtime)
    stat: dict | None = None


_NOTHING = object()
#: Status -> its string value (``Status.value`` is an enum property, slow in a per-node loop)
_STATUS_VALUE = {s: s.value for s in py_trees.common.Status}


def _hold(request: Any) -> Any:
    """``request`` frozen in place (no predicted subject motion)."""
    if not np.any(request.subject_velocity):
        return request
    return replace(request, subject_velocity=np.zeros(3))


def _shot_dirs(shots: Any) -> list[str] | None:
    dirs = getattr(shots, "dirs", None)
    if dirs:
        return [str(d) for d in dirs]
    found = set()
    for name in getattr(shots, "names", []):
        loc = getattr(shots.get(name), "location", None)
        if loc is not None and getattr(loc, "file", None):
            found.add(str(Path(loc.file).parent))
    return sorted(found) or None


_DECORATOR_SNAKE = {
    "Timeout": "timeout", "SessionTimeout": "timeout", "Retry": "retry", "Repeat": "repeat", "OneShot": "oneshot",
    "EternalGuard": "eternal_guard", "CueGuard": "eternal_guard", "Inverter": "inverter",
    "SuccessIsFailure": "success_is_failure", "SuccessIsRunning": "success_is_running",
    "FailureIsSuccess": "failure_is_success", "FailureIsRunning": "failure_is_running",
    "RunningIsSuccess": "running_is_success", "RunningIsFailure": "running_is_failure", "PassThrough": "pass_through",
}


def node_type(node: py_trees.behaviour.Behaviour) -> str:
    """The YAML type of a py_trees node built from a tree file."""
    if isinstance(node, py_trees.composites.Parallel):
        return "parallel"
    if isinstance(node, py_trees.composites.Selector):
        return "selector"
    if isinstance(node, py_trees.composites.Sequence):
        return "sequence"
    yt = getattr(node, "yaml_type", None)
    if yt:
        return yt
    for cls in type(node).__mro__:
        if cls.__name__ in _DECORATOR_SNAKE:
            return _DECORATOR_SNAKE[cls.__name__]
    return TAG_TYPES.get(type(node).__name__, type(node).__name__.lower())


def node_label(node: py_trees.behaviour.Behaviour) -> str:
    t = node_type(node)
    if hasattr(node, "label") and callable(node.label):
        return node.label()
    if t in ("sequence", "selector"):
        return t + (" (memory)" if getattr(node, "memory", False) else "")
    if t == "parallel":
        pol = getattr(node, "policy_name", type(node.policy).__name__)
        return f"parallel {pol}"
    if t == "timeout":
        return f"timeout {node.duration:g}s"
    if t == "retry":
        return f"retry {node.num_failures}"
    if t == "repeat":
        return f"repeat {node.num_success}"
    if t == "eternal_guard":
        try:
            return "eternal_guard " + str(node.get_input("condition"))
        except Exception:
            return "eternal_guard"
    if t == "oneshot":
        return f"oneshot {node.policy.name.lower()}"
    return t


def structure(node: py_trees.behaviour.Behaviour) -> dict:
    """Nested ``{name, path, type, label, children}``; subtree instances appear as ``subtree`` nodes."""

    def short(n: py_trees.behaviour.Behaviour) -> str:
        return n.name.rsplit(".", 1)[-1]

    def rec(n: py_trees.behaviour.Behaviour) -> dict:
        kids = []
        for c in n.children:
            d = rec(c)
            # a subtree instance adds one more dotted component to the child's name
            rel = c.name[len(n.name) + 1:] if c.name.startswith(n.name + ".") else c.name
            if rel.count(".") >= 1:
                inst = rel.split(".")[0]
                d = {"name": inst, "path": f"{n.name}.{inst}", "type": "subtree", "label": f"subtree {inst}",
                     "status_of": c.name, "children": [d]}
            kids.append(d)
        return {"name": short(n), "path": n.name, "type": node_type(n), "label": node_label(n), "children": kids}

    top = rec(node)
    return top
