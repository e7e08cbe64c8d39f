"""Sphinx configuration of the fuzzysmc documentation (``make docs``).

Three pages are generated at build time into ``docs/_generated`` (not committed): the
executed tutorial (``docs/tutorial.py`` run cell by cell, its output shown under each cell),
the list of examples (from the header comment of each ``examples/*.toml``) and the table of
the top-level namespace (from ``fuzzysmc.__all__``).
"""

from __future__ import annotations

import contextlib
import io
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT / "src"))

import fuzzysmc  # noqa: E402

project = "fuzzysmc"
author = "the fuzzysmc authors"
release = version = fuzzysmc.__version__
extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "tutorial.py"]
myst_heading_anchors = 3
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
autodoc_member_order = "bysource"
autodoc_typehints = "none"
html_theme = "alabaster"
html_static_path: list[str] = []
suppress_warnings = ["myst.xref_missing"]  # links to repository files outside docs/


def _cells(text: str):
    """(kind, source) of the ``# %%`` cells of a literate script."""
    cells, kind, lines = [], None, []
    for line in text.splitlines():
        if line.startswith("# %%"):
            if kind is not None:
                cells.append((kind, "\n".join(lines).strip("\n")))
            kind, lines = ("markdown" if "[markdown]" in line else "code"), []
        else:
            lines.append(line[2:] if kind == "markdown" and line.startswith("# ") else
                         "" if kind == "markdown" and line == "#" else line)
    if kind is not None:
        cells.append((kind, "\n".join(lines).strip("\n")))
    return cells


def executed_tutorial(path: Path) -> str:
    """The tutorial as Markdown: text cells, code cells and what each code cell printed."""
    namespace: dict = {"__name__": "__tutorial__"}
    out = []
    for kind, source in _cells(path.read_text()):
        if kind == "markdown":
            out.append(source)
            continue
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf):
            exec(compile(source, str(path), "exec"), namespace)  # noqa: S102 - our own script
        out.append(f"```python\n{source}\n```")
        if buf.getvalue().strip():
            out.append(f"```text\n{buf.getvalue().rstrip()}\n```")
    return "\n\n".join(out) + "\n"


def examples_page() -> str:
    lines = ["# Examples", "", "Each example is one TOML file in `examples/`, run end to end by "
             "`fuzzysmc report examples/NAME.toml` (and `model`, `design`, `simulate`, "
             "`compare`, `campaign`). The text below is each file's own header.", ""]
    for path in sorted((ROOT / "examples").glob("*.toml")):
        header = []
        for line in path.read_text().splitlines():
            if not line.startswith("#"):
                break
            header.append(line[1:].strip())
        lines += [f"## {path.name}", "", "```text", *header, "```", ""]
    return "\n".join(lines)


def toplevel_table() -> str:
    rows = ["| name | kind | summary |", "|---|---|---|"]
    for name in fuzzysmc.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(fuzzysmc, name)
        doc = (obj.__doc__ or "").strip().splitlines()[0].replace("|", "\\|")
        kind = "class" if isinstance(obj, type) else "function"
        rows.append(f"| `fuzzysmc.{name}` | {kind} | {doc} |")
    return "\n".join(rows) + "\n"


SUBPACKAGES = ("fuzzy", "plants", "modeling", "design", "control", "sim", "analysis",
               "campaign", "deploy", "config")


def constants_table() -> str:
    """The registries and constants of the subpackages, with their entries."""
    import importlib
    import inspect

    rows = ["| name | entries |", "|---|---|"]
    for pkg in SUBPACKAGES:
        module = importlib.import_module(f"fuzzysmc.{pkg}")
        for name in module.__all__:
            obj = getattr(module, name)
            if isinstance(obj, type) or callable(obj) or inspect.ismodule(obj):
                continue
            if hasattr(obj, "names"):  # a typed C struct: its fields
                items = list(obj.names)
            elif isinstance(obj, str | int | float):
                items = [obj]
            else:
                items = [getattr(k, "name", k) for k in obj]
            rows.append(f"| `fuzzysmc.{pkg}.{name}` | {', '.join(f'`{i}`' for i in items)} |")
    return "\n".join(rows) + "\n"


def _generate() -> None:
    gen = DOCS / "_generated"
    gen.mkdir(exist_ok=True)
    (gen / "tutorial.md").write_text(executed_tutorial(DOCS / "tutorial.py"))
    (gen / "examples.md").write_text(examples_page())
    (gen / "toplevel.md").write_text(toplevel_table())
    (gen / "constants.md").write_text(constants_table())


_generate()


def _escape_bars(app, what, name, obj, options, lines) -> None:
    """Docstrings write absolute values and norms as |x| and ||x||: literal bars in RST."""
    for k, line in enumerate(lines):
        lines[k] = line.replace("|", "\\|")


def setup(app):
    app.connect("autodoc-process-docstring", _escape_bars, priority=100)
