"""Instantiate a tree description with py_trees' own XML parser.

The director never builds py_trees nodes by hand: it lowers the YAML to BehaviorTree.CPP
XML (:mod:`stargazer.director.bt_xml`) and hands that to
:mod:`py_trees.parsers.behaviour_tree_xml`, whose remapping table gives subtree namespaces,
constant ports and ``{key}`` remapping their reference semantics::

    problems = Problems()
    doc = load_tree("trees/stargazer.yaml", problems, shot_names=library.names)
    problems.raise_if_any()
    root = build_tree(to_xml(doc), ctx=DirectorContext(), namespace="/director1")
    root.tick_once()
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import py_trees
from py_trees.parsers import behaviour_tree_xml as bt_parser

from .bt_xml import MAIN_ID
from .context import DirectorContext
from .behaviours import node_registry


def build_tree(root: ET.Element, ctx: DirectorContext | None = None, namespace: str = "/",
               main_tree_id: str = MAIN_ID) -> py_trees.behaviour.Behaviour:
    """The py_trees tree for ``root`` (a ``<root>`` element), with leaves bound to ``ctx``.

    ``namespace`` scopes every blackboard key of the tree (two directors in one process
    must not share keys); it mirrors what ``parse_behaviour_tree_xml`` does with ``/``.
    """
    registry = node_registry(ctx)
    bt_index = bt_parser.build_bt_index(root)
    if main_tree_id not in bt_index:
        raise ValueError(f"BehaviorTree with ID '{main_tree_id}' not found.")
    bt_elem = bt_index[main_tree_id]
    remapping = bt_parser.build_subtree_remapping(bt_elem, bt_index, {}, namespace)
    tree = bt_parser.build_tree_from_xml(bt_elem, remapping_table=remapping, node_registry=registry,
                                         bt_index=bt_index, subtree_namespace=namespace, parent_names_str="")
    seen: set[str] = set()
    for node in tree.iterate():
        if node.name in seen:
            raise ValueError(f"Duplicate node name found: {node.name}.")
        seen.add(node.name)
    return tree


def dispose_tree(root: py_trees.behaviour.Behaviour) -> None:
    """Stop a tree and release its blackboard clients (the stored values stay)."""
    try:
        root.stop(py_trees.common.Status.INVALID)
    except Exception:  # pragma: no cover - stopping must never break a reload
        pass
    storage = py_trees.blackboard.Blackboard.storage
    for node in root.iterate():
        for client in list(getattr(node, "blackboards", [])):
            # node-local constants die with their node; shared keys stay
            for key in list(client.remappings.values()):
                if "__const" in key:
                    storage.pop(key, None)
            try:
                client.unregister(clear=False)
            except Exception:  # pragma: no cover
                pass
