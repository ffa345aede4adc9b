"""The wheel holds every package of the source tree: pyproject.toml lists its packages
one by one (the tree's folders are not camplan's import names), so a package added to
core/ or gui/ and not listed there would be missing from an install while the source
tree's tests pass."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOP = {"core": "camplan.core", "gui": "camplan.gui", "resources": "camplan.resources"}


def _listed() -> set:
    text = (ROOT / "pyproject.toml").read_text()
    block = re.search(r"^\[tool\.setuptools\]\s*\npackages = \[(.*?)\]", text, re.S | re.M)
    assert block, "pyproject.toml lists no [tool.setuptools] packages"
    return set(re.findall(r'"([\w.]+)"', block.group(1)))


def _in_the_tree() -> set:
    out = set()
    for folder, name in TOP.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder)
            if "__pycache__" in rel.parts:
                continue
            out.add(".".join([name, *rel.parts]))
    return out


def test_every_package_of_the_tree_is_in_the_wheel_and_no_other():
    tree, listed = _in_the_tree(), _listed()
    assert tree - listed == set(), "packages missing from pyproject.toml"
    assert listed - tree == set(), "pyproject.toml lists packages the tree does not hold"
