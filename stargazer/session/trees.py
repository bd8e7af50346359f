"""Which tree file a take uses: a path as given, else one of the bundled trees.

::

    resolve_tree("trees/object-lock.yaml")   # a path as given, else relative to the repository
    resolve_tree("gaze")                     # a bundled tree by name
    DEFAULT_TREE                             # the tree a take uses when none is named
"""

from __future__ import annotations

from pathlib import Path

from ..errors import UserError
from ..resources import bundled_dir

ROOT = Path(__file__).resolve().parents[2]
#: the tree a take uses when none is named
DEFAULT_TREE = "trees/stargazer.yaml"


def resolve_tree(tree: str) -> Path:
    """A tree path as given, else relative to the repository (``stargazer``, ``trees/x.yaml``)."""
    p = Path(tree)
    if p.exists():
        return p
    trees = bundled_dir("trees")
    for cand in (ROOT / tree, trees / tree, trees / f"{tree}.yaml", trees / Path(tree).name):
        if cand.exists():
            return cand
    raise UserError(f"{tree}: no such tree file")
