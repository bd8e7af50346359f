"""The director's behaviour-tree leaves, built on :class:`py_trees.ports.PortsMixin`.

Every leaf reads its parameters through typed input ports, so a tree file's literal values,
subtree parameters and ``{key}`` references all resolve exactly as in
:mod:`py_trees.parsers.behaviour_tree_xml` (constants become node-local keys, ``{key}``
references become blackboard keys scoped to the subtree namespace).  What a leaf *decides*
(a shot, a modifier, a recovery treatment) goes to the :class:`DirectorContext`, not to
the blackboard, so the director stays the single owner of its output.

Leaves (XML tag -> YAML spelling)::

    Cue            cue: raise_hand for 1.0s      condition on a cue flag (hold / debounce / not)
    Planner        planner: infeasible           condition on the planner's feedback
    Shot           shot: object                  run a shot from the ShotLibrary (RUNNING)
    Framing        framing: tight                set the framing modifier
    Angle          angle: high                   set the angle modifier
    ResetModifiers reset                         framing normal, angle standard
    SetBlackboard  set: {locked: true}           write a blackboard key
    CheckBlackboard check: {locked: true}        compare a blackboard key
    Hold / Widen / SafeFraming                   recovery treatments of the active shot
    Wait           wait: 2s                      RUNNING for a while, then SUCCESS
    AlwaysSuccess / AlwaysFailure / AlwaysRunning

Three py_trees classes get a thin constructor adapter (their tick logic is py_trees' own):
``Timeout`` runs on the session clock instead of the wall clock (scripted timelines and
replays tick faster than real time), ``Parallel`` accepts its policy by name (including
``success_on_selected``), and ``EternalGuard`` takes its condition as a cue-condition string.
"""

import functools
import time
from typing import Any

import py_trees
from py_trees.common import Status
from py_trees.ports import CONST_PREFIX, NoDataAvailable, PortInformation, PortsMixin
from py_trees.ports_utils import is_instance_of_type

from .context import DirectorContext
from .language import parse_condition

#: str first: py_trees' string conversion tries union members in order, and constants
#: are converted by the node's declared ``type`` instead
Scalar = str | bool | int | float

_MISSING = object()

_RUNNING, _INVALID = Status.RUNNING, Status.INVALID
#: ``Behaviour.tick`` checks ``new_status not in list(Status)``; the same members, built once
_STATUSES = tuple(Status)
_pt_logging = py_trees.logging
_Blackboard = py_trees.blackboard.Blackboard
#: value types whose isinstance answer depends on the type alone (cacheable per port)
_SCALARS = frozenset((str, bool, int, float))
_INFO = py_trees.logging.Level.INFO


class _Leaf(PortsMixin, py_trees.behaviour.Behaviour):
    """Common plumbing: the context, and cached reads of ports bound to constants.

    ``tick`` and ``stop`` are py_trees' :class:`~py_trees.behaviour.Behaviour` ones step for
    step; they only skip formatting the debug log lines when py_trees' logging level is above
    DEBUG (py_trees formats them eagerly; at DEBUG level py_trees' own methods run unchanged).
    A tree ticks every leaf 30 times a second, so this is most of a leaf's cost.
    """

    INPUT_PORTS: dict[str, PortInformation]
    OUTPUT_PORTS: dict[str, PortInformation] = {}
    #: YAML spelling, used by displays
    yaml_type = ""

    def __init__(self, name: str, ctx: DirectorContext | None = None, behaviour_class_name: str | None = None):
        super().__init__(name=name, behaviour_class_name=behaviour_class_name)
        self.ctx = ctx if ctx is not None else DirectorContext()
        self._static: dict[str, Any] | None = None
        self._bound: dict[str, tuple] = {}

    def tick(self):  # noqa: D102 - Behaviour.tick, without eager debug formatting
        if _pt_logging.level < _INFO:
            yield from super().tick()
            return
        if self.status != _RUNNING:
            self.initialise()
        new_status = self.update()
        if new_status not in _STATUSES:
            self.logger.error(f"A behaviour returned an invalid status, setting to INVALID [{new_status}][{self.name}]")
            new_status = _INVALID
        if new_status != _RUNNING:
            self.stop(new_status)
        self.status = new_status
        yield self

    def stop(self, new_status: Status) -> None:  # noqa: D102 - Behaviour.stop, without eager debug formatting
        if _pt_logging.level < _INFO:
            super().stop(new_status)
            return
        self.terminate(new_status)
        self.status = new_status
        self.iterator = self.tick()

    def _compute_static(self) -> dict[str, Any]:
        static: dict[str, Any] = {}
        for port in self.input_ports():
            key = self._get_blackboard_key(port)
            bound_to_const = CONST_PREFIX in key or key.endswith("__const")
            if bound_to_const or not self.blackboard_client.exists(port) and self._is_node_local(key):
                try:
                    static[port] = self.get_input(port)
                except NoDataAvailable:
                    static[port] = _MISSING
        return static

    def _is_node_local(self, key: str) -> bool:
        return key == self._default_port_storage_key(key.rsplit("/", 1)[-1])

    def port(self, name: str) -> Any:
        """The value of input port ``name`` (None when it has no data)."""
        if self._static is None:
            self._static = self._compute_static()
        v = self._static.get(name, _MISSING)
        if v is not _MISSING:
            return v
        if name in self._static:
            return None
        try:
            return self._read_bound(name)
        except NoDataAvailable:
            return None

    def _read_bound(self, name: str) -> Any:
        """``get_input(name)`` for a port bound to a blackboard key, with the lookups cached.

        The fast path covers the common case exactly (the key is registered, has a value that
        is not None and is a plain scalar of the port's type, no activity stream is recording
        reads); anything else goes through py_trees' own ``get_input``, which then returns,
        falls back to the default, or raises just as it always does.
        """
        plan = self._bound.get(name)
        if plan is None:
            if name not in self.input_ports():
                return self.get_input(name)  # KeyError, as py_trees raises it
            client = self.blackboard_client
            abs_name = _Blackboard.absolute_name(client.namespace, name)
            plan = self._bound[name] = (client, abs_name, client.remappings.get(abs_name), self.input_ports()[name].data_type, {})
        client, abs_name, key, port_type, type_ok = plan
        if key is None or _Blackboard.activity_stream is not None:
            return self.get_input(name)
        if abs_name not in client.read and abs_name not in client.write and abs_name not in client.exclusive:
            return self.get_input(name)
        value = _Blackboard.storage.get(key, _MISSING)
        if value is _MISSING or value is None:
            return self.get_input(name)
        vt = type(value)
        ok = type_ok.get(vt)
        if ok is None:
            if vt not in _SCALARS:
                return self.get_input(name)
            ok = type_ok[vt] = is_instance_of_type(value, port_type)
        if not ok:
            return self.get_input(name)  # raises py_trees' TypeError
        return value

    def label(self) -> str:
        """A short description for tree displays."""
        return self.yaml_type

    def ports_for_display(self) -> dict[str, Any]:
        out = {}
        for p in self.input_ports():
            key = self._get_blackboard_key(p)
            if CONST_PREFIX in key or self._is_node_local(key):
                out[p] = self.port(p)
            else:
                out[p] = "{" + key.rsplit("/", 1)[-1] + "}"
        return out


def _fmt_s(x: float) -> str:
    return f"{x:g}s"


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    return str(v)


class Cue(_Leaf):
    """SUCCESS while a cue flag has been on (debounced) for ``hold`` seconds; else FAILURE."""

    yaml_type = "cue"
    INPUT_PORTS = {
        "cue": PortInformation(str, description="cue flag name (stargazer.cues.cueset.FLAGS)"),
        "hold": PortInformation(float, default_value=0.0, description="seconds the cue must stay on"),
        "debounce": PortInformation(float, default_value=0.0, description="ignore off-gaps shorter than this (s)"),
        "negate": PortInformation(bool, default_value=False, description="succeed when the cue is off instead"),
    }
    flag_prefix = ""

    _plan: Any = None

    def _all_static(self) -> bool:
        if self._static is None:
            self._static = self._compute_static()
        return all(p in self._static for p in self.input_ports())

    def _make_plan(self) -> Any:
        """(tracker, hold, negate, label) when every port is a constant, else False."""
        name = self.port("cue")
        if name is None or not self._all_static():
            return False
        negate = bool(self.port("negate"))
        tracker = self.ctx.tracker(self.flag_prefix + name, self.port("debounce") or 0.0)
        return tracker, self.port("hold") or 0.0, negate, ("not " if negate else "") + name

    def update(self) -> Status:
        plan = self._plan
        if plan is None:
            plan = self._plan = self._make_plan()
        if plan:  # constant ports: the same tracker, hold and label every tick
            tracker, hold, negate, label = plan
            if tracker.held(hold, self.ctx.t) != negate:
                self.ctx.condition_succeeded(label, self)
                return Status.SUCCESS
            return Status.FAILURE
        name = self.port("cue")
        if name is None:
            self.feedback_message = "no cue name"
            return Status.FAILURE
        hold = self.port("hold") or 0.0
        tracker = self.ctx.tracker(self.flag_prefix + name, self.port("debounce") or 0.0)
        on = tracker.held(hold, self.ctx.t)
        if self.port("negate"):
            on = not on
        if on:
            self.ctx.condition_succeeded(("not " if self.port("negate") else "") + name, self)
            return Status.SUCCESS
        return Status.FAILURE

    def label(self) -> str:
        p = self.ports_for_display()
        text = ("not " if p.get("negate") is True else "") + str(p.get("status" if "status" in p else "cue"))
        if p.get("hold"):
            text += f" for {_fmt_s(p['hold'])}" if isinstance(p["hold"], float) else f" for {p['hold']}"
        if p.get("debounce"):
            text += f" debounce {_fmt_s(p['debounce'])}" if isinstance(p["debounce"], float) else f" debounce {p['debounce']}"
        return text


class Planner(Cue):
    """Condition on the planner's feedback: ``status`` is ``infeasible`` or ``fallback``."""

    yaml_type = "planner"
    INPUT_PORTS = {
        "status": PortInformation(str, description="infeasible | fallback"),
        "hold": PortInformation(float, default_value=0.0),
        "debounce": PortInformation(float, default_value=0.0),
        "negate": PortInformation(bool, default_value=False),
    }

    def port(self, name: str) -> Any:
        return super().port("status" if name == "cue" else name)

    def _make_plan(self) -> Any:
        if not self._all_static():
            return False
        status = self.port("status")
        tracker = self.ctx.tracker(f"planner_{status}", self.port("debounce") or 0.0)
        return tracker, self.port("hold") or 0.0, bool(self.port("negate")), f"planner_{status}"

    def update(self) -> Status:
        plan = self._plan
        if plan is None:
            plan = self._plan = self._make_plan()
        if plan:
            tracker, hold, negate, label = plan
            if tracker.held(hold, self.ctx.t) != negate:
                self.ctx.condition_succeeded(label, self)
                return Status.SUCCESS
            return Status.FAILURE
        status = self.port("status")
        tracker = self.ctx.tracker(f"planner_{status}", self.port("debounce") or 0.0)
        on = tracker.held(self.port("hold") or 0.0, self.ctx.t) != bool(self.port("negate"))
        if on:
            self.ctx.condition_succeeded(f"planner_{status}", self)
            return Status.SUCCESS
        return Status.FAILURE

    def label(self) -> str:
        return "planner " + Cue.label(self)


class Shot(_Leaf):
    """Run a shot: RUNNING while it is available (its subject is tracked), else FAILURE.

    ``preempt`` lets this shot cut in before the active shot's minimum dwell has passed
    (use it for shots started by an explicit cue).
    """

    yaml_type = "shot"
    INPUT_PORTS = {
        "shot": PortInformation(str, description="shot name (shots/*.yaml)"),
        "preempt": PortInformation(bool, default_value=False, description="ignore the active shot's minimum dwell"),
        "dwell": PortInformation(float, default_value=-1.0, description="minimum dwell once started (s); -1: the shot's min_dwell"),
    }

    def update(self) -> Status:
        shot = self.port("shot")
        if shot is None or not self.ctx.available(shot):
            self.feedback_message = f"{shot}: subject not available"
            return Status.FAILURE
        self.ctx.propose_shot(shot, bool(self.port("preempt")), self)
        return Status.RUNNING

    def label(self) -> str:
        p = self.ports_for_display()
        text = f"shot {p.get('shot')}" + (" (preempt)" if p.get("preempt") is True else "")
        d = p.get("dwell")
        if d is not None and not (isinstance(d, float) and d < 0):
            text += f" dwell {_fmt_s(d) if isinstance(d, float) else d}"
        return text


class _Modifier(_Leaf):
    axis = ""
    INPUT_PORTS = {"value": PortInformation(str, description="modifier value")}

    def update(self) -> Status:
        value = self.port("value")
        if value is None:
            return Status.FAILURE
        self.ctx.set_modifier(self.axis, value, self)
        return Status.SUCCESS

    def label(self) -> str:
        return f"{self.axis} {self.ports_for_display().get('value')}"


class Framing(_Modifier):
    """Set the framing modifier (``normal`` | ``tight``); SUCCESS."""

    yaml_type = "framing"
    axis = "framing"
    INPUT_PORTS = {"value": PortInformation(str, description="normal | tight")}


class Angle(_Modifier):
    """Set the angle modifier (``standard`` | ``high``); SUCCESS."""

    yaml_type = "angle"
    axis = "angle"
    INPUT_PORTS = {"value": PortInformation(str, description="standard | high")}


class ResetModifiers(_Leaf):
    """Framing back to normal and angle back to standard; SUCCESS."""

    yaml_type = "reset"
    INPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        self.ctx.set_modifier("framing", "normal", self)
        self.ctx.set_modifier("angle", "standard", self)
        return Status.SUCCESS

    def label(self) -> str:
        return "reset framing + angle"


def convert_value(value: Any, type_name: str) -> Any:
    """Convert a port value (possibly a string from XML) to ``type_name``."""
    if not isinstance(value, str) or type_name == "str":
        if type_name == "float" and isinstance(value, int) and not isinstance(value, bool):
            return float(value)
        return value
    if type_name == "bool":
        return value.strip().lower() in ("true", "1", "yes", "on")
    if type_name == "int":
        return int(value)
    if type_name == "float":
        return float(value)
    return value


class SetBlackboard(_Leaf):
    """Write ``value`` to the blackboard key ``output_key``; SUCCESS."""

    yaml_type = "set"
    INPUT_PORTS = {"value": PortInformation(Scalar, description="value to write")}
    OUTPUT_PORTS = {"output_key": PortInformation(Scalar, description="blackboard key written")}

    def __init__(self, name: str, type: str = "str", ctx: DirectorContext | None = None, behaviour_class_name: str | None = None):
        super().__init__(name=name, ctx=ctx, behaviour_class_name=behaviour_class_name)
        self.value_type = type

    def update(self) -> Status:
        value = self.port("value")
        if value is None:
            return Status.FAILURE
        self._set_output("output_key", convert_value(value, self.value_type))
        return Status.SUCCESS

    def label(self) -> str:
        key = self._get_blackboard_key("output_key").rsplit("/", 1)[-1]
        return f"set {key} = {_fmt(self.ports_for_display().get('value'))}"


class CheckBlackboard(_Leaf):
    """SUCCESS when the key ``input_key`` equals ``value``; FAILURE otherwise (or when unset)."""

    yaml_type = "check"
    INPUT_PORTS = {
        "input_key": PortInformation(Scalar, description="blackboard key read"),
        "value": PortInformation(Scalar, description="expected value"),
    }

    def __init__(self, name: str, type: str = "str", ctx: DirectorContext | None = None, behaviour_class_name: str | None = None):
        super().__init__(name=name, ctx=ctx, behaviour_class_name=behaviour_class_name)
        self.value_type = type

    def update(self) -> Status:
        actual = self.port("input_key")
        expected = self.port("value")
        if actual is None or expected is None:
            return Status.FAILURE
        if convert_value(actual, self.value_type) == convert_value(expected, self.value_type):
            self.ctx.condition_succeeded(self._get_blackboard_key("input_key").rsplit("/", 1)[-1], self)
            return Status.SUCCESS
        return Status.FAILURE

    def label(self) -> str:
        p = self.ports_for_display()
        return f"check {str(p.get('input_key')).strip('{}')} == {_fmt(p.get('value'))}"


class _Treatment(_Leaf):
    INPUT_PORTS: dict[str, PortInformation] = {}
    treatment = ""

    def update(self) -> Status:
        self.ctx.treatment = self.treatment
        return Status.RUNNING

    def label(self) -> str:
        return self.treatment


class Hold(_Treatment):
    """Keep the camera on the last framed subject (RUNNING)."""

    yaml_type = treatment = "hold"


class Widen(_Treatment):
    """Hold, widened to the library's nearest safe framing (RUNNING)."""

    yaml_type = treatment = "widen"


class SafeFraming(_Leaf):
    """Replace this tick's request by ``ShotLibrary.safe_request`` of it; SUCCESS."""

    yaml_type = "safe_framing"
    INPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        self.ctx.safe = True
        return Status.SUCCESS

    def label(self) -> str:
        return "safe framing"


class Wait(_Leaf):
    """RUNNING for ``duration`` seconds of session time after it starts, then SUCCESS."""

    yaml_type = "wait"
    INPUT_PORTS = {"duration": PortInformation(float, description="seconds")}

    def initialise(self) -> None:
        self._start = self.ctx.t

    def update(self) -> Status:
        duration = self.port("duration") or 0.0
        return Status.SUCCESS if self.ctx.t - self._start >= duration - 1e-9 else Status.RUNNING

    def label(self) -> str:
        d = self.ports_for_display().get("duration")
        return f"wait {_fmt_s(d) if isinstance(d, float) else d}"


class AlwaysSuccess(_Leaf):
    yaml_type = "success"
    INPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        return Status.SUCCESS


class AlwaysFailure(_Leaf):
    yaml_type = "failure"
    INPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        return Status.FAILURE


class AlwaysRunning(_Leaf):
    yaml_type = "running"
    INPUT_PORTS: dict[str, PortInformation] = {}

    def update(self) -> Status:
        return Status.RUNNING


# ---------------------------------------------------------------------------------------
# constructor adapters around py_trees' own composites/decorators (not registered globally:
# the py_trees parser only uses them when given this module's registry)


class SessionTimeout(PortsMixin, py_trees.decorators.Timeout, register=False):
    """py_trees' :class:`~py_trees.decorators.Timeout`, measured on the session clock.

    ``duration`` is an input port so a subtree parameter can set it.
    """

    INPUT_PORTS = {"duration": PortInformation(float, default_value=5.0, description="timeout (s)")}
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour,
                 ctx: DirectorContext | None = None, behaviour_class_name: str | None = None):
        super().__init__(name=name, child=child, behaviour_class_name=behaviour_class_name)
        self.ctx = ctx
        self._deadline = 0.0

    def setup_ports(self, *args: Any, **kwargs: Any) -> None:
        super().setup_ports(*args, **kwargs)
        self.duration = float(self.get_input("duration"))

    def initialise(self) -> None:
        super().initialise()
        if self.ctx is not None:
            self._deadline = self.ctx.t + self.duration

    def update(self) -> Status:
        if self.ctx is not None:
            # py_trees compares time.monotonic() with finish_time; express the session deadline
            # in that clock so the decision (and feedback message) stay py_trees' own.
            self.finish_time = time.monotonic() + (self._deadline - self.ctx.t)
        return super().update()


POLICIES = ("success_on_all", "success_on_one", "success_on_selected")


class NamedPolicyParallel(PortsMixin, py_trees.composites.Parallel, register=False):
    """py_trees' :class:`~py_trees.composites.Parallel` with its policy given by name."""

    INPUT_PORTS: dict[str, PortInformation] = {}
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, children: list | None = None, policy: str = "success_on_all",
                 synchronise: bool = True, selected: str = "", behaviour_class_name: str | None = None):
        children = list(children or [])
        P = py_trees.common.ParallelPolicy
        if policy == "success_on_one":
            pol: Any = P.SuccessOnOne()
        elif policy == "success_on_selected":
            wanted = [s.strip() for s in selected.replace(",", ";").split(";") if s.strip()]
            by_name = {c.name.rsplit(".", 1)[-1]: c for c in children}
            missing = [w for w in wanted if w not in by_name]
            if missing:
                raise ValueError(f"success_on_selected: no child named {', '.join(missing)}")
            pol = P.SuccessOnSelected(children=[by_name[w] for w in wanted], synchronise=synchronise)
        elif policy == "success_on_all":
            pol = P.SuccessOnAll(synchronise=synchronise)
        else:
            raise ValueError(f"unknown parallel policy '{policy}'")
        self.policy_name = policy
        self.selected_names = selected
        super().__init__(name=name, policy=pol, children=children, behaviour_class_name=behaviour_class_name)


class CueGuard(PortsMixin, py_trees.decorators.EternalGuard, register=False):
    """py_trees' :class:`~py_trees.decorators.EternalGuard` whose condition is a cue condition.

    ``condition`` is the compact form of a cue condition: ``"[not] CUE [for 1s] [debounce 0.2s]"``.
    """

    INPUT_PORTS = {"condition": PortInformation(str, description="cue condition, e.g. 'point for 0.5s'")}
    OUTPUT_PORTS: dict[str, PortInformation] = {}

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, ctx: DirectorContext | None = None,
                 behaviour_class_name: str | None = None):
        self.ctx = ctx if ctx is not None else DirectorContext()
        self._parsed: tuple | None = None
        self._parsed_text: str | None = None
        super().__init__(name=name, child=child, condition=self._check, behaviour_class_name=behaviour_class_name)

    def _check(self) -> bool:
        text = self.get_input("condition")
        if text != self._parsed_text:
            self._parsed = parse_condition(text)
            self._parsed_text = text
        negate, cue, hold, debounce = self._parsed
        on = self.ctx.tracker(cue, debounce).held(hold, self.ctx.t) != negate
        if on:
            self.ctx.condition_succeeded(("not " if negate else "") + cue, self)
        return on


LEAVES: tuple[type[_Leaf], ...] = (
    Cue, Planner, Shot, Framing, Angle, ResetModifiers, SetBlackboard, CheckBlackboard,
    Hold, Widen, SafeFraming, Wait, AlwaysSuccess, AlwaysFailure, AlwaysRunning,
)

#: XML tags that this module's registry maps onto adapted py_trees classes
ADAPTERS = {"Timeout": SessionTimeout, "Parallel": NamedPolicyParallel, "EternalGuard": CueGuard}


def node_registry(ctx: DirectorContext | None = None) -> dict[str, Any]:
    """``{xml_tag: constructor}`` for :func:`py_trees.parsers.behaviour_tree_xml` (ctx injected)."""
    reg: dict[str, Any] = {}
    for cls in LEAVES:
        reg[cls.__name__] = functools.partial(cls, ctx=ctx) if ctx is not None else cls
    reg["Timeout"] = functools.partial(SessionTimeout, ctx=ctx) if ctx is not None else SessionTimeout
    reg["Parallel"] = NamedPolicyParallel
    reg["EternalGuard"] = functools.partial(CueGuard, ctx=ctx) if ctx is not None else CueGuard
    return reg
