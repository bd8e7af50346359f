"""What the tree's leaves see each tick: the cues, the planner's feedback and the session clock.

One :class:`DirectorContext` lives as long as a :class:`~stargazer.director.director.Director`
(it survives hot reloads, so hold timers and debounced cues carry over).  Each tick the
director calls :meth:`DirectorContext.begin`; leaves then read cues through
:class:`CueTracker` objects and report what they chose through :meth:`propose_shot`,
:meth:`set_modifier` and :meth:`request_treatment`::

    ctx = DirectorContext()
    tracker = ctx.tracker("raise_hand", debounce=0.2)
    ctx.begin(Cues(t=0.0, flags={"raise_hand": True}))
    ctx.begin(Cues(t=1.1, flags={"raise_hand": True}))
    tracker.held(1.0)            # True: on (debounced) for at least 1.0 s
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

#: pseudo-flags fed from the planner's feedback (``planner: infeasible`` in a tree)
PLANNER_FLAGS = {
    "planner_infeasible": "the planner reported the shot infeasible",
    "planner_fallback": "the planner fell back to its previous plan",
}

EPS = 1e-9


@dataclass(frozen=True)
class PlannerFeedback:
    """What the planner said about the last request (``status`` is PlanResult.status)."""

    status: str = "ok"
    infeasible: bool = False


class CueTracker:
    """A cue flag with an off-delay (``debounce``) and the time it has been on.

    ``debounce`` bridges gaps shorter than itself: the tracked signal turns off only after the
    raw flag has been false for ``debounce`` seconds.  :meth:`held` then asks whether the
    tracked signal has been on for at least ``hold`` seconds.
    """

    __slots__ = ("flag", "debounce", "on", "on_since", "last_raw_on")

    def __init__(self, flag: str, debounce: float = 0.0):
        self.flag = flag
        self.debounce = float(debounce)
        self.on = False
        self.on_since = 0.0
        self.last_raw_on = -1e18

    def update(self, raw: bool, t: float) -> None:
        if raw:
            self.last_raw_on = t
            if not self.on:
                self.on, self.on_since = True, t
        elif self.on and t - self.last_raw_on >= self.debounce - EPS:
            self.on = False

    def held(self, hold: float, t: float) -> bool:
        return self.on and t - self.on_since >= hold - EPS


class DirectorContext:
    """Per-tick state shared by the leaves of one director (never stored on the blackboard)."""

    def __init__(self) -> None:
        self.t = 0.0
        self.cues: Any = None
        self.feedback: PlannerFeedback | None = None
        self.flags: dict[str, bool] = {}
        self._trackers: dict[tuple[str, float], CueTracker] = {}
        self.tick_index = -1
        # filled by the leaves during one tick
        self.proposal: tuple[str, bool, Any] | None = None  # (shot, preempt, node)
        self.treatment: str | None = None  # "hold" | "widen" | None
        self.safe = False
        self.modifier_writes: list[tuple[str, str, Any]] = []  # (axis, value, node)
        self.succeeded_conditions: list[tuple[str, Any]] = []  # (label, node)
        #: shot availability, answered by the director (name -> bool)
        self.available = lambda name: True

    # ------------------------------------------------------------------ ticking
    def begin(self, cues: Any, feedback: PlannerFeedback | None = None) -> None:
        """Start a tick: update every tracker from the raw flags."""
        self.tick_index += 1
        self.t = float(cues.t)
        self.cues = cues
        self.feedback = feedback
        flags = dict(cues.flags)
        flags["planner_infeasible"] = bool(feedback is not None and feedback.infeasible)
        flags["planner_fallback"] = bool(feedback is not None and feedback.status == "fallback")
        self.flags = flags
        for tracker in self._trackers.values():
            tracker.update(bool(flags.get(tracker.flag, False)), self.t)
        self.proposal = None
        self.treatment = None
        self.safe = False
        self.modifier_writes = []
        self.succeeded_conditions = []

    def tracker(self, flag: str, debounce: float = 0.0) -> CueTracker:
        """The shared tracker for ``(flag, debounce)``; created on first use."""
        key = (flag, round(float(debounce), 6))
        tr = self._trackers.get(key)
        if tr is None:
            tr = self._trackers[key] = CueTracker(flag, debounce)
            if self.cues is not None:
                tr.update(bool(self.flags.get(flag, False)), self.t)
        return tr

    # ------------------------------------------------------------------ leaf reports
    def propose_shot(self, shot: str, preempt: bool, node: Any) -> None:
        if self.proposal is None:
            self.proposal = (shot, preempt, node)

    def set_modifier(self, axis: str, value: str, node: Any) -> None:
        self.modifier_writes.append((axis, value, node))

    def condition_succeeded(self, label: str, node: Any) -> None:
        self.succeeded_conditions.append((label, node))

    def cause_of(self, node: Any) -> str | None:
        """The last condition that succeeded this tick and gates ``node``.

        A condition gates a node when their lowest common ancestor is a sequence or a
        decorator (a selector or parallel between them means the condition was a sibling
        alternative, not a reason).
        """
        if node is None:
            return None
        import py_trees

        ancestors = {}
        p = node
        while p is not None:
            ancestors[id(p)] = p
            p = p.parent
        for label, cond in reversed(self.succeeded_conditions):
            q = cond.parent
            while q is not None and id(q) not in ancestors:
                q = q.parent
            if q is None:
                continue
            if isinstance(q, (py_trees.composites.Sequence, py_trees.decorators.Decorator)):
                return label
        return None
