"""Lower a checked :class:`~stargazer.director.language.TreeDoc` to BehaviorTree.CPP v4 XML.

The XML is both the export format (``stargazer tree export FILE --xml``, openable in Groot2
thanks to its ``TreeNodesModel``) and what the director instantiates at run time with
py_trees' own :mod:`py_trees.parsers.behaviour_tree_xml`, so the exported file and the
running tree cannot drift apart::

    root = to_xml(doc)                       # xml.etree.ElementTree.Element <root BTCPP_format="4">
    text = to_string(doc)                    # pretty-printed file contents

Composites and decorators use the tags py_trees' parser knows (``Sequence``/``Selector``
with ``memory``, ``Parallel`` with ``policy``, decorators named after their py_trees class);
subtrees are ``<BehaviorTree ID=...>`` templates instantiated by ``<SubTree ID=... name=...>``
with their parameters as ports (``{key}`` = remapped blackboard key, anything else = constant).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any

from .language import ONESHOT_POLICIES, Node, Ref, TreeDoc, format_condition

MAIN_ID = "main"

COMPOSITE_TAGS = {"sequence": "Sequence", "selector": "Selector", "parallel": "Parallel"}
DECORATOR_TAGS = {
    "timeout": "Timeout", "retry": "Retry", "repeat": "Repeat", "oneshot": "OneShot",
    "eternal_guard": "EternalGuard", "inverter": "Inverter", "success_is_failure": "SuccessIsFailure",
    "success_is_running": "SuccessIsRunning", "failure_is_success": "FailureIsSuccess",
    "failure_is_running": "FailureIsRunning", "running_is_success": "RunningIsSuccess",
    "running_is_failure": "RunningIsFailure", "pass_through": "PassThrough",
}
LEAF_TAGS = {
    "cue": "Cue", "planner": "Planner", "shot": "Shot", "framing": "Framing", "angle": "Angle",
    "reset": "ResetModifiers", "set": "SetBlackboard", "check": "CheckBlackboard", "wait": "Wait",
    "hold": "Hold", "widen": "Widen", "safe_framing": "SafeFraming", "success": "AlwaysSuccess",
    "failure": "AlwaysFailure", "running": "AlwaysRunning",
}
#: yaml type for every tag (inverse maps)
TAG_TYPES = {v: k for d in (COMPOSITE_TAGS, DECORATOR_TAGS, LEAF_TAGS) for k, v in d.items()}
TAG_TYPES["SubTree"] = "subtree"
CONDITION_TAGS = {"Cue", "Planner", "CheckBlackboard"}


def xml_value(v: Any) -> str:
    if isinstance(v, Ref):
        return str(v)
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def auto_name(node: Node) -> str:
    """A readable default name for a node without ``name:``."""
    p = node.params
    t = node.type

    def plain(v: Any) -> str:
        return v.key if isinstance(v, Ref) else str(v)

    if t == "cue":
        return ("not_" if p.get("not") is True else "") + plain(p.get("cue", "cue"))
    if t == "planner":
        return "planner_" + str(p.get("status", "status"))
    if t == "shot":
        return plain(p.get("shot", "shot"))
    if t in ("framing", "angle"):
        return f"{t}_{plain(p.get(t, ''))}"
    if t in ("set", "check"):
        return f"{t}_{p.get('key', '')}"
    if t == "subtree":
        return str(p.get("subtree", "subtree"))
    if t == "eternal_guard":
        return "guard_" + plain(p.get("cue", ""))
    return t


def assign_names(children: list[Node]) -> list[str]:
    """Unique names for siblings: explicit names first, then auto names with _2, _3 ..."""
    taken = {c.name for c in children if c.name}
    out = []
    used: set[str] = set()
    for c in children:
        if c.name:
            out.append(c.name)
            used.add(c.name)
            continue
        base = auto_name(c).replace(".", "_").replace("/", "_").replace(" ", "_") or c.type
        name, i = base, 2
        while name in used or name in taken:
            name, i = f"{base}_{i}", i + 1
        used.add(name)
        out.append(name)
    return out


def _node_el(node: Node, name: str) -> ET.Element:
    t, p = node.type, node.params
    attrs: dict[str, str] = {"name": name}
    if t in COMPOSITE_TAGS:
        tag = COMPOSITE_TAGS[t]
        if t == "parallel":
            attrs["policy"] = str(p.get("policy", "success_on_all"))
            attrs["synchronise"] = xml_value(p.get("synchronise", True))
            if p.get("selected"):
                attrs["selected"] = ";".join(p["selected"])
        else:
            attrs["memory"] = xml_value(p.get("memory", False))
    elif t in DECORATOR_TAGS:
        tag = DECORATOR_TAGS[t]
        if t == "timeout":
            attrs["duration"] = xml_value(p.get("duration", 5.0))
        elif t == "retry":
            attrs["num_failures"] = xml_value(p.get("num_failures", 1))
        elif t == "repeat":
            attrs["num_success"] = xml_value(p.get("num_success", 1))
        elif t == "oneshot":
            attrs["policy"] = ONESHOT_POLICIES[p.get("policy", "on_success")]
        elif t == "eternal_guard":
            cue = p.get("cue")
            attrs["condition"] = str(cue) if isinstance(cue, Ref) else format_condition(
                bool(p.get("not", False)), str(cue), float(p.get("for", 0.0)), float(p.get("debounce", 0.0)))
    elif t == "subtree":
        tag = "SubTree"
        attrs = {"ID": str(p["subtree"]), "name": name}
        for k, v in p.items():
            if k != "subtree":
                attrs[k] = xml_value(v)
    else:
        tag = LEAF_TAGS[t]
        if t in ("cue", "planner"):
            if t == "cue":
                attrs["cue"] = xml_value(p["cue"])
            else:
                attrs["status"] = xml_value(p["status"])
            for yk, xk in (("for", "hold"), ("debounce", "debounce"), ("not", "negate")):
                if yk in p:
                    attrs[xk] = xml_value(float(p[yk]) if yk != "not" and not isinstance(p[yk], Ref) else p[yk])
        elif t == "shot":
            attrs["shot"] = xml_value(p["shot"])
            if "preempt" in p:
                attrs["preempt"] = xml_value(p["preempt"])
            if "dwell" in p:
                attrs["dwell"] = xml_value(p["dwell"])
        elif t in ("framing", "angle"):
            attrs["value"] = xml_value(p[t])
        elif t == "set":
            attrs["output_key"] = "{" + p["key"] + "}"
            attrs["value"] = xml_value(p["value"])
            attrs["type"] = p.get("type", "str")
        elif t == "check":
            attrs["input_key"] = "{" + p["key"] + "}"
            attrs["value"] = xml_value(p["value"])
            attrs["type"] = p.get("type", "str")
        elif t == "wait":
            attrs["duration"] = xml_value(p["duration"])
    el = ET.Element(tag, attrs)
    names = assign_names(node.children)
    for child, cname in zip(node.children, names):
        el.append(_node_el(child, cname))
    return el


def _root_name(node: Node) -> str:
    return assign_names([node])[0]


_BT_TYPES = {"bool": "bool", "int": "int", "float": "double", "duration": "double"}


def _port_type(pinfo: Any) -> str:
    t = pinfo.data_type
    return {bool: "bool", int: "int", float: "double", str: "std::string"}.get(t, "BT::Any")


def _nodes_model(doc: TreeDoc, used_tags: set[str]) -> ET.Element:
    from . import behaviours as N

    model = ET.Element("TreeNodesModel")
    leaf_classes = {cls.__name__: cls for cls in N.LEAVES}
    for tag in sorted(used_tags):
        if tag in leaf_classes:
            cls = leaf_classes[tag]
            kind = "Condition" if tag in CONDITION_TAGS else "Action"
            el = ET.SubElement(model, kind, {"ID": tag})
            for pname, info in cls.INPUT_PORTS.items():
                pe = ET.SubElement(el, "input_port", {"name": pname, "type": _port_type(info)})
                if info.has_default:
                    pe.set("default", xml_value(info.default_value))
                pe.text = info.description or None
            for pname, info in cls.OUTPUT_PORTS.items():
                ET.SubElement(el, "output_port", {"name": pname, "type": _port_type(info)}).text = info.description or None
            if tag in ("SetBlackboard", "CheckBlackboard"):
                ET.SubElement(el, "input_port", {"name": "type", "type": "std::string", "default": "str"}).text = "bool | int | float | str"
        elif tag in DECORATOR_TAGS.values():
            el = ET.SubElement(model, "Decorator", {"ID": tag})
            ports = {"Timeout": [("duration", "double")], "Retry": [("num_failures", "int")],
                     "Repeat": [("num_success", "int")], "OneShot": [("policy", "std::string")],
                     "EternalGuard": [("condition", "std::string")]}.get(tag, [])
            for pname, ptype in ports:
                ET.SubElement(el, "input_port", {"name": pname, "type": ptype})
        elif tag == "Parallel":
            el = ET.SubElement(model, "Control", {"ID": "Parallel"})
            for pname, ptype in (("policy", "std::string"), ("synchronise", "bool"), ("selected", "std::string")):
                ET.SubElement(el, "input_port", {"name": pname, "type": ptype})
        elif tag in ("Sequence", "Selector"):
            el = ET.SubElement(model, "Control", {"ID": tag})
            ET.SubElement(el, "input_port", {"name": "memory", "type": "bool", "default": "false"})
    for sd in doc.subtrees.values():
        el = ET.SubElement(model, "SubTree", {"ID": sd.name})
        for p in sd.params.values():
            attrs = {"name": p.name, "type": _BT_TYPES.get(p.type, "std::string")}
            if p.has_default:
                attrs["default"] = xml_value(p.default)
            ET.SubElement(el, "input_port", attrs).text = p.type
    return model


def to_xml(doc: TreeDoc, with_model: bool = True) -> ET.Element:
    """The whole document as a ``<root BTCPP_format="4">`` element (subtrees inlined)."""
    root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": MAIN_ID})
    if doc.blackboard:
        root.append(ET.Comment(" blackboard: " + ", ".join(f"{k}={xml_value(v)} ({t})" for k, (t, v, _l) in doc.blackboard.items()) + " "))
    if doc.main is not None:
        main = ET.SubElement(root, "BehaviorTree", {"ID": MAIN_ID})
        main.append(_node_el(doc.main, _root_name(doc.main)))
    else:
        del root.attrib["main_tree_to_execute"]
    for sd in doc.subtrees.values():
        if sd.root is None:
            continue
        attrs = {"ID": sd.name}
        for p in sd.params.values():
            if p.has_default:
                attrs[p.name] = xml_value(p.default)
        bt = ET.SubElement(root, "BehaviorTree", attrs)
        bt.append(_node_el(sd.root, _root_name(sd.root)))
    if with_model:
        used = {el.tag for el in root.iter()} - {"root", "BehaviorTree", "SubTree"}
        used = {t for t in used if isinstance(t, str)}
        root.append(_nodes_model(doc, used))
    return root


def to_string(doc: TreeDoc) -> str:
    root = to_xml(doc)
    ET.indent(root, space="  ")
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
