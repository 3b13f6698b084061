"""Sphinx configuration of the vsme documentation (``sphinx-build -W docs docs/_build``)."""

from __future__ import annotations

import vsme

project = "vsme"
author = "vsme developers"
release = vsme.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]
nitpicky = True

autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_typehints = "none"  # numpydoc sections carry types, shapes and units
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

html_theme = "alabaster"
html_theme_options = {"description": "Variable structure multi-rate estimator for HDD seek control",
                       "fixed_sidebar": True}
html_static_path: list[str] = []

# ---------------------------------------------------------------- the API pages
# Written from the package tree at every build, so that every module is documented
# once, where it is defined (re-exported names are not documented again).
def _write_api() -> None:
    import pkgutil
    from pathlib import Path

    here = Path(__file__).parent
    mods = [m for m in pkgutil.walk_packages(vsme.__path__, "vsme.") if not m.name.endswith("__main__")]
    packages = {m.name for m in mods if m.ispkg} | {"vsme"}
    names = ["vsme"] + sorted(m.name for m in mods)
    lines = ["API reference", "=============", "",
             "Every module of the package, grouped by floor (see :doc:`architecture`); numpydoc docstrings with",
             "shapes, units and the paper's equation numbers.", ""]
    for name in names:
        lines += [name, "-" * len(name), "", f".. automodule:: {name}"]
        # a package's names are documented in the modules that define them
        lines += ["   :no-members:", ""] if name in packages else [""]
    (here / "api.rst").write_text("\n".join(lines), encoding="utf-8")


_write_api()


# ---------------------------------------------------------------- cross-references
# Warnings are errors (``-W``) and every reference must resolve (``nitpicky``). A name
# re-exported by a package (``vsme.Design``) or given relative to the module it is used
# in (``SeekSystem.from_config``) is resolved to the one documented object whose full
# name ends with it; names outside vsme (numpy, scipy, python-control, ...) are code,
# not links, since the build has no network for other projects' inventories.
nitpick_ignore_regex = [
    (r"py:.*", r"(collections|enum|typing|pathlib|numpy|scipy|control|numba|pyarrow|dask|distributed|matplotlib|tqdm)(\..*)?"),
]


def _resolve_by_suffix(app, env, node, contnode):  # type: ignore[no-untyped-def]
    if node.get("refdomain") != "py":
        return None
    from sphinx.util.nodes import make_refnode

    target = node["reftarget"].removeprefix("~").removeprefix("vsme.")
    here = node.get("py:module") or ""
    domain = env.get_domain("py")
    hits = [name for name in domain.objects if name == target or name.endswith("." + target)]
    if len(hits) > 1:  # prefer the current module's package, then the shortest (least nested) name
        near = [h for h in hits if here and h.startswith(here.rsplit(".", 1)[0] + ".")] or hits
        depth = min(h.count(".") for h in near)
        hits = [h for h in near if h.count(".") == depth]
    if len(hits) != 1:
        return None
    obj = domain.objects[hits[0]]
    return make_refnode(app.builder, node["refdoc"], obj.docname, obj.node_id, contnode, hits[0])


def _skip_aliases(app, what, name, obj, skip, options):  # type: ignore[no-untyped-def]
    import types

    return True if isinstance(obj, types.GenericAlias) else None


def setup(app):  # type: ignore[no-untyped-def]
    app.connect("missing-reference", _resolve_by_suffix)
    app.connect("autodoc-skip-member", _skip_aliases)
