"""Sphinx configuration of the gnc_slosh documentation.

Build: ``sphinx-build -W --keep-going -n -b html docs docs/_build/html`` (README).  The
file-format reference (``reference/file_formats.rst``) and the command-line reference
(``reference/cli_help.txt``) are generated here at every build from the schema the readers
use and from the argument parser, so neither can drift from the code.
"""

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
os.environ.setdefault("MPLBACKEND", "Agg")

import gnc_slosh  # noqa: E402
from gnc_slosh.description.schema import format_reference  # noqa: E402

project = "gnc_slosh"
author = "gnc_slosh contributors"
release = version = gnc_slosh.__version__
copyright = "gnc_slosh contributors, BSD-3-Clause"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "pitch_plane.md", "examples/README.rst", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.json",
                    "auto_examples/*.md5", "auto_examples/*.codeobj.json", "sg_execution_times.rst"]
html_theme = "furo"
html_title = f"gnc_slosh {release}"
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3

autodoc_typehints = "none"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_class_members_toctree = False

sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "write_computation_times": False,
    "reset_modules": ("matplotlib",),
    "within_subsection_order": "FileNameSortKey",
}

# References to third-party types (no intersphinx: the build must not need the network).
nitpick_ignore_regex = [
    (r"py:.*", r"(numpy|np|scipy|control|matplotlib|cvxpy|pathlib|collections|typing|abc|"
               r"enum)\..*"),
    (r"py:class", r"(ndarray|array_like|array-like|callable|optional|Path|StateSpace|"
                  r"Figure|Axes|path)"),
]


def _generate(app):
    ref = HERE / "reference"
    ref.mkdir(exist_ok=True)
    text = format_reference()
    target = ref / "file_formats.rst"
    if not target.exists() or target.read_text() != text:
        target.write_text(text)
    from gnc_slosh.cli import build_parser
    parser = build_parser()
    out = ["$ gnc-slosh --help", parser.format_help()]
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        out += [f"$ gnc-slosh {name} --help", p.format_help()]
    (ref / "cli_help.txt").write_text("\n".join(out))


def _lookup(target, module):
    """``(object, full name)`` of what a reference target names (absolute, relative to
    ``module``, or a short name defined in some gnc_slosh module), or ``(None, None)``."""
    import importlib

    def walk(name):
        parts = name.split(".")
        for i in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except ImportError:
                continue
            try:
                for a in parts[i:]:
                    obj = getattr(obj, a)
            except AttributeError:
                return None
            return obj
        return None

    for name in [target] + ([f"{module}.{target}"] if module else []):
        obj = walk(name)
        if obj is not None:
            return obj, name
    head = target.split(".")[0]
    for modname, mod in sorted(sys.modules.items()):
        if modname.startswith("gnc_slosh") and mod is not None and hasattr(mod, head):
            obj = walk(f"{modname}.{target}")
            if obj is not None:
                return obj, f"{modname}.{target}"
    return None, None


_DOCUMENTED = {}


def _resolve_alias(app, env, node, contnode):
    """Resolve a reference to an object by its identity, not its spelling.

    The public names are documented where they are exported (``gnc_slosh.analysis.
    danger_zone``); docstrings also reach them through aliases (``gnc_slosh.danger_zone``,
    ``gnc_slosh.analysis.margins.loop_margins``) or short names.  Such a reference is linked
    to the documented entry of the same object.  A reference to a real but non-public object
    (a private kernel) is rendered as plain code; a reference to nothing stays a warning.
    """
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    if not (target.startswith("gnc_slosh") or "." not in target or node.get("py:module")):
        return None
    py = env.get_domain("py")
    if not _DOCUMENTED:
        for name, entry in list(py.objects.items()):
            obj, _ = _lookup(name, None)
            if obj is not None:
                _DOCUMENTED.setdefault(id(obj), name)
    obj, found = _lookup(target, node.get("py:module"))
    if obj is None or not found.startswith("gnc_slosh"):
        return None
    name = _DOCUMENTED.get(id(obj))
    if name is None:
        return contnode
    return py.resolve_xref(env, node.get("refdoc"), app.builder, "obj", name, node, contnode)


def setup(app):
    app.connect("builder-inited", _generate)
    app.connect("missing-reference", _resolve_alias)
