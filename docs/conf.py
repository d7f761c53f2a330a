"""Sphinx configuration of rne's documentation.

Build (from the repository's root)::

    pip install ".[docs]"
    python -m sphinx -W --keep-going -b html docs docs/_build/html

Three parts of the site are generated here, on every build, from the
repository itself, so that they never go stale (see ``docs/.gitignore``):

* ``api/``: one autosummary table per public namespace, listing exactly the
  names of its ``__all__`` (for `rne` grouped by topic); autosummary then
  writes one page per name from its docstring;
* ``notebooks/``: copies of ``notebooks/*.ipynb``, rendered with their stored
  outputs (never executed);
* ``benchmarks/``: the committed result tables ``benchmarks/results/*.md``
  and their figures, each headed by the machine and date it was measured on.

MathJax is loaded from a local copy when Debian's ``libjs-mathjax`` is
installed (no network is needed to read the pages), from its CDN otherwise.
"""

from __future__ import annotations

import importlib
import inspect
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
# document the checkout these docs belong to, installed or not
sys.path.insert(0, str(ROOT))
os.environ.setdefault("MPLBACKEND", "Agg")

import rne  # noqa: E402

# -- project ---------------------------------------------------------------------------------------

project = "rne"
author = "the rne authors"
copyright = "rne authors, MIT license"
release = rne.__version__
version = ".".join(release.split(".")[:2])

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",  # Markdown pages (it includes myst-parser) and the notebooks
]

exclude_patterns = ["_build", "**.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]
html_static_path = ["_static"]
html_css_files = ["rne.css"]
# `name` in a docstring is a cross-reference where it resolves, plain code otherwise
default_role = "py:obj"
nitpicky = False
# no network: no intersphinx inventories are fetched
intersphinx_mapping: dict = {}

# -- autodoc, autosummary, numpydoc ------------------------------------------------------------------

# autosummary_generate: the generated API pages, set at the end of this file
autosummary_imported_members = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"  # the docstrings state the types (NumPy convention)
autodoc_preserve_defaults = True

numpydoc_show_class_members = False  # class pages list their members through autodoc
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set = set()  # the docstrings are rendered, not linted
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = True

# -- MyST and notebooks --------------------------------------------------------------------------------

myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
nb_execution_mode = "off"  # the notebooks are stored executed, with their outputs
nb_merge_streams = True
suppress_warnings = [
    # the notebooks carry outputs of types with no HTML rendering (e.g. widget state)
    "mystnb.unknown_mime_type",
]

# -- HTML ----------------------------------------------------------------------------------------------

html_theme = "pydata_sphinx_theme"
html_title = f"rne {release}"
html_theme_options = {
    "navbar_persistent": ["search-field"],  # a search box always in view
    "navigation_with_keys": False,
    "header_links_before_dropdown": 8,
    "navbar_align": "left",
    "show_toc_level": 2,
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_sidebars = {page: [] for page in ["index", "concepts", "craig", "coming_from"]}
html_show_sourcelink = False
html_last_updated_fmt = None

# MathJax: a local copy (Debian's libjs-mathjax, MathJax 2) copied into _static/mathjax at the end of
# the build, or the CDN's MathJax 3 (Sphinx's default) where there is none
MATHJAX_SOURCE = Path(os.environ.get("RNE_DOCS_MATHJAX", "/usr/share/javascript/mathjax"))
LOCAL_MATHJAX = (MATHJAX_SOURCE / "MathJax.js").is_file()
if LOCAL_MATHJAX:
    mathjax_path = "mathjax/MathJax.js?config=TeX-AMS_CHTML"
    mathjax2_config = {
        "tex2jax": {"inlineMath": [["\\(", "\\)"]], "displayMath": [["\\[", "\\]"]],
                    "processEscapes": True, "processClass": "math|output_latex", "ignoreClass": "document"},
        "CommonHTML": {"linebreaks": {"automatic": True}},
        "messageStyle": "none",
    }
# the parts of MathJax 2 that TeX input with CommonHTML output needs
_MATHJAX_PARTS = ["MathJax.js", "config/TeX-AMS_CHTML.js", "extensions", "jax/input/TeX", "jax/output/CommonHTML",
                  "jax/element", "fonts/HTML-CSS/TeX/woff", "localization/en"]


def _copy_mathjax(app, exception):
    if exception is not None or not LOCAL_MATHJAX or app.builder.format != "html":
        return
    target = Path(app.outdir) / "_static" / "mathjax"
    for part in _MATHJAX_PARTS:
        src, dst = MATHJAX_SOURCE / part, target / part
        if not src.exists():
            continue
        if src.is_dir():
            shutil.copytree(src, dst, dirs_exist_ok=True)
        else:
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)


# autosummary's one-line summaries end at the first ". "; where that falls inside an inline literal
# (``a, ... b``) the cut line would not parse: take the whole first paragraph instead
import sphinx.ext.autosummary as _autosummary  # noqa: E402

_extract_summary = _autosummary.extract_summary


def _summary(doc, document):
    summary = _extract_summary(doc, document)
    if summary.count("``") % 2:
        paragraph = []
        for line in doc:
            if not line.strip():
                if paragraph:
                    break
                continue
            paragraph.append(line.strip())
        summary = " ".join(paragraph)
    return summary


_autosummary.extract_summary = _summary


def _resolve_short_names(app, env, node, contnode):
    """Docstrings name objects as rne exports them (`Model`, `simulate`, `rne.model.Model`): link those too."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    candidates = []
    if target.startswith("rne.model."):
        candidates.append("rne." + target[len("rne.model."):])
    if not target.startswith("rne."):
        candidates.append("rne." + target)
    domain = env.get_domain("py")
    for candidate in candidates:
        found = domain.resolve_xref(env, node.get("refdoc"), app.builder, node.get("reftype", "obj"), candidate,
                                    node, contnode)
        if found is not None:
            return found
    return None


def setup(app):
    if LOCAL_MATHJAX:  # every page: the navigation shows titles with math (notebook titles) on pages without any
        app.set_html_assets_policy("always")
    app.connect("build-finished", _copy_mathjax)
    app.connect("missing-reference", _resolve_short_names)


# -- generated pages -------------------------------------------------------------------------------------

GENERATED_NOTE = ".. This page is generated by docs/conf.py on every build: edit conf.py, not this file.\n\n"


def _write(path: Path, text: str) -> None:
    """Write ``text`` unless the file already holds it (keeps Sphinx's incremental builds incremental)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


# `rne`'s own names, by topic; a name of rne.__all__ missing here lands in "Other", one listed here
# but no longer public is dropped, so the page always lists exactly rne.__all__
RNE_GROUPS = [
    ("Models", "Arms from tables, files and Pinocchio; the built-in scenes and inertias are in "
     ":doc:`rne.models` and :doc:`rne.inertia`.", ["Link", "Model"]),
    ("Dynamics", "Inverse and forward dynamics and their terms, batched over leading axes.",
     ["rnea", "mass_matrix", "bias_torques", "gravity_torques", "coriolis_matrix", "friction_torques",
      "forward_dynamics", "energy", "cartesian_dynamics", "compile", "jit"]),
    ("Derivatives and linearization", "Exact derivatives of the dynamics and linear models.",
     ["rnea_derivatives", "forward_dynamics_derivatives", "linearize"]),
    ("Kinematics", "Poses, Jacobians and per-link velocities and accelerations.",
     ["fkine", "jacobian", "jacobian_dot", "link_kinematics"]),
    ("Simulation", "Craig's UPDATE, simulation runs and their records.",
     ["update", "simulate", "Trajectory"]),
    ("Identification", "The torque regressor, base parameters and least-squares identification.",
     ["parameters", "parameter_names", "regressor", "base_parameters", "BaseParameters", "identify",
      "Identified", "excitation", "Excitation", "pseudo_inertia"]),
    ("Warnings and errors", "", ["StabilityWarning", "CoulombWarning", "ConditioningWarning", "LimitError"]),
]
# modules of rne.__all__ get a page of their own (below); the version string is no object to document
RNE_MODULE_NAMES = {n for n in rne.__all__ if inspect.ismodule(getattr(rne, n, None))} | {"__version__"}

# the public namespaces beside `rne` itself: module, title, names (None: the module's __all__)
SUBPACKAGES = [
    ("rne.models", "Built-in models", None),
    ("rne.inertia", "Inertias of solids", None),
    ("rne.simulation", "Simulation internals", None),
    ("rne.plot", "Figures (matplotlib)", None),
    ("rne.view", "The browser viewer (viser)", None),
    ("rne.view.shapes", "What the browser viewer draws", None),
    ("rne.symbolic", "Closed forms (sympy)", None),
    ("rne.distributed", "Ensembles on a cluster (dask.distributed)", None),
    ("rne.urdf", "URDF and Pinocchio", None),
    ("rne.exercises", "Craig's chapter 6, worked", None),
    ("rne.transform", "The parameter layout, payloads and mounts", None),
    ("rne.codegen", "Generated code and the compiled tier", []),
    ("rne.codegen.cache", "Each model's kernels", None),
    ("rne.codegen.policy", "Which path a call takes", ["use_kernel", "pays", "compile_cost", "Meter", "lanes_pay"]),
    ("rne.engine", "The engine: check, choose, run", ["evaluate", "wrenched", "one_state", "reference",
                                                       "run_compiled", "on_floats", "on_rows", "singular_error",
                                                       "overflow_error", "compile_kernels"]),
    ("rne.codegen.compiled", "The compiled tier (numba)", ["available", "loaded", "on_disk", "cache_dir",
                                                           "CacheWarning", "over_cores"]),
]
# any other module that rne.__all__ exports gets its page too, titled by its docstring's first line
SUBPACKAGES += [(f"rne.{n}", (getattr(rne, n).__doc__ or n).strip().splitlines()[0].rstrip("."), None)
                for n in sorted(RNE_MODULE_NAMES - {"__version__"})
                if f"rne.{n}" not in {module for module, _, _ in SUBPACKAGES}]
# names that exist but whose docstrings cannot be rendered: (module, name) -> reason
EXCLUDED: dict[tuple[str, str], str] = {}


def _kind(obj) -> str:
    if inspect.isclass(obj):
        return "class"
    if callable(obj):
        return "function"
    return "data"


_STUBS: set[str] = set()  # the pages autosummary is asked for, by file name


def _table(module: str, names: list[str]) -> str:
    _STUBS.update(f"{module}.{n}.rst" for n in names)
    lines = [f".. currentmodule:: {module}", "", ".. autosummary::", "   :toctree: generated", ""]
    lines += [f"   {n}" for n in names]
    return "\n".join(lines) + "\n\n"


def _public(module: str, names: list[str] | None) -> list[str]:
    mod = importlib.import_module(module)
    chosen = list(getattr(mod, "__all__", [])) if names is None else names
    return [n for n in chosen if hasattr(mod, n) and (module, n) not in EXCLUDED]


def _attribute_docs(module: str) -> set[str]:
    """Names of the module's data that carry their own documentation (a ``#:`` comment or a docstring after)."""
    from sphinx.pycode import ModuleAnalyzer

    try:
        return {name for (_, name) in ModuleAnalyzer.for_module(module).find_attr_docs()}
    except Exception:  # a module without source
        return set()


def _top_level(obj) -> str | None:
    """The name under which `rne` itself exports ``obj``: such objects are documented once, there."""
    for name in rne.__all__:
        if name not in RNE_MODULE_NAMES and getattr(rne, name, None) is obj:
            return name
    return None


def _generate_api() -> list[str]:
    api = DOCS / "api"
    # the top level: rne.__all__ by topic
    public = [n for n in rne.__all__ if n not in RNE_MODULE_NAMES and (("rne", n) not in EXCLUDED)]
    text = [GENERATED_NOTE, "rne\n===\n\n", ".. automodule:: rne\n   :no-members:\n\n",
            "Every name of ``rne.__all__``, by topic.  ``rne.__version__`` is the version string "
            f"(``{rne.__version__}`` here).  The modules it exports have pages of their own: "
            + ", ".join(f":doc:`rne.{n}`" for n in sorted(RNE_MODULE_NAMES - {"__version__"})) + ".\n\n"]
    seen = set()
    for title, intro, names in RNE_GROUPS:
        names = [n for n in names if n in public]
        seen.update(names)
        if names:
            text += [f"{title}\n{'-' * len(title)}\n\n", f"{intro}\n\n" if intro else "", _table("rne", names)]
    rest = [n for n in public if n not in seen]
    if rest:
        text += ["Other\n-----\n\n", _table("rne", rest)]
    _write(api / "rne.rst", "".join(text))

    pages = ["rne"]
    for module, title, names in SUBPACKAGES:
        mod = importlib.import_module(module)
        chosen = _public(module, names)
        heading = f"``{module}``: {title}"
        body = [GENERATED_NOTE, f"{heading}\n{'=' * len(heading)}\n\n",
                f".. automodule:: {module}\n   :no-members:\n\n"]
        elsewhere = [n for n in chosen if _top_level(getattr(mod, n)) is not None]
        functions = [n for n in chosen if _kind(getattr(mod, n)) != "data" and n not in elsewhere]
        documented = _attribute_docs(module)
        data = [n for n in chosen if _kind(getattr(mod, n)) == "data" and n in documented]
        undocumented = [n for n in chosen if _kind(getattr(mod, n)) == "data" and n not in documented]
        if functions:
            body.append(_table(module, functions))
        if elsewhere:
            body.append("Also available here, documented under `rne`: "
                        + ", ".join(f":py:obj:`{n} <rne.{_top_level(getattr(mod, n))}>`" for n in elsewhere)
                        + ".\n\n")
        if data or undocumented:
            body.append("Constants\n---------\n\n")
            body += [f".. autodata:: {module}.{n}\n   :no-value:\n\n" for n in data]
            if undocumented:
                body.append("Also defined (see the module's description above): "
                            + ", ".join(f"``{n}``" for n in undocumented) + ".\n\n")
        _write(api / f"{module}.rst", "".join(body))
        pages.append(module)

    excluded = "".join(f"* ``{m}.{n}``: {why}\n" for (m, n), why in EXCLUDED.items())
    index = [GENERATED_NOTE, "API reference\n=============\n\n",
             "Every public name: `rne` itself (``rne.__all__``) and its public subpackages.  Each page is "
             "the object's docstring; shapes are written ``(..., n)`` for a batch of states with ``n`` "
             "joints, units in brackets.\n\n",
             ".. toctree::\n   :maxdepth: 1\n\n"] + [f"   {p}\n" for p in pages]
    if excluded:
        index.append("\nNot rendered here (see ``help()``):\n\n" + excluded)
    _write(api / "index.rst", "".join(index))
    for stub in (api / "generated").glob("*.rst"):  # pages of names no longer public
        if stub.name not in _STUBS:
            stub.unlink()
    return [f"api/{page}.rst" for page in pages]


def _generate_notebooks() -> None:
    src, dst = ROOT / "notebooks", DOCS / "notebooks"
    dst.mkdir(exist_ok=True)
    books = sorted(src.glob("*.ipynb"))
    for book in books:
        data = book.read_bytes()
        target = dst / book.name
        if not target.exists() or target.read_bytes() != data:
            target.write_bytes(data)
    for stale in dst.glob("*.ipynb"):
        if not (src / stale.name).exists():
            stale.unlink()
    intro = (src / "README.md").read_text(encoding="utf-8") if (src / "README.md").exists() else ""
    # the notebooks' own README, with the notebook names turned into links
    for book in books:
        intro = intro.replace(f"`{book.stem}`", f"[`{book.stem}`]({book.stem}.ipynb)")
    intro = re.sub(r"^# .*\n", "", intro, count=1)
    page = ["<!-- generated by docs/conf.py on every build from notebooks/README.md -->\n\n",
            "# Notebooks\n\n",
            "The notebooks of the repository's `notebooks/` folder, shown with the outputs they were "
            "stored with (they are not run to build these pages).\n\n", intro, "\n\n",
            "```{toctree}\n:maxdepth: 1\n:hidden:\n\n"] + [f"{b.stem}\n" for b in books] + ["```\n"]
    _write(dst / "index.md", "".join(page))


def _measured(path: Path, text: str) -> tuple[str, str]:
    """The machine and the date a results file states, or what can be said of them."""
    cpu = re.search(r"^- CPU: (.+)$", text, re.M)
    if cpu:
        machine = cpu.group(1).strip()
    else:
        cores = re.search(r"(\d+)-core machine", text)
        machine = f"a {cores.group(1)}-core machine (no CPU model recorded)" if cores else "not recorded"
    date = re.search(r"^- date: (\S+)", text, re.M)
    if date:
        return machine, date.group(1)
    # else the date of the commit that last changed the file, if the file is as committed
    try:
        def git(*args):
            return subprocess.run(["git", *args, "--", str(path)], cwd=ROOT, capture_output=True, text=True,
                                  timeout=30).stdout.strip()
        out = "" if git("status", "--porcelain") else git("log", "-1", "--format=%cs")
    except (OSError, subprocess.SubprocessError):
        out = ""
    return machine, (f"{out} (the date the results were committed; the file records none)" if out
                     else "not recorded")


BENCHMARK_ORDER = ["latency", "batch", "kinematics", "derivatives", "identification", "integrators", "ensemble",
                   "distributed", "plot"]


def _generate_benchmarks() -> None:
    src, dst = ROOT / "benchmarks" / "results", DOCS / "benchmarks"
    dst.mkdir(exist_ok=True)
    for png in src.glob("*.png"):
        target = dst / png.name
        if not target.exists() or target.read_bytes() != png.read_bytes():
            shutil.copy2(png, target)
    results = sorted(src.glob("*.md"), key=lambda p: (BENCHMARK_ORDER.index(p.stem) if p.stem in BENCHMARK_ORDER
                                                     else len(BENCHMARK_ORDER), p.stem))
    for res in results:
        text = res.read_text(encoding="utf-8")
        machine, date = _measured(res, text)
        title = re.match(r"# (.+)\n", text)
        body = text[title.end():] if title else text
        heading = title.group(1) if title else res.stem
        page = (f"<!-- generated by docs/conf.py on every build from benchmarks/results/{res.name} -->\n\n"
                f"# {heading}\n\n"
                f":::{{admonition}} Measured on\n:class: note\n\n"
                f"- machine: {machine}\n- date: {date}\n- file: `benchmarks/results/{res.name}`\n:::\n\n"
                + body)
        _write(dst / res.name, page)
    for stale in dst.glob("*.md"):
        if stale.name != "index.md" and not (src / stale.name).exists():
            stale.unlink()
    index = ("<!-- generated by docs/conf.py on every build -->\n\n# Benchmarks\n\n"
             "The result tables committed in `benchmarks/results/`, as the benchmark scripts wrote them, with "
             "their figures. Each page starts with the machine and the date of its measurement. The machines "
             "were shared 2-core machines: absolute times move by tens of percent between runs, ratios less. "
             "Rerun a benchmark with `python benchmarks/bench_NAME.py` (most take `--quick` for a short run).\n\n"
             "| results | machine | date |\n|---|---|---|\n")
    for res in results:
        machine, date = _measured(res, res.read_text(encoding="utf-8"))
        index += f"| [{res.stem}]({res.stem}.md) | {machine} | {date.split(' (')[0]} |\n"
    index += "\n```{toctree}\n:maxdepth: 1\n:hidden:\n\n" + "".join(f"{r.stem}\n" for r in results) + "```\n"
    _write(dst / "index.md", index)


# the pages whose autosummary tables get stub pages: named here, so that a page new since the last build gets
# them in an incremental build too (autosummary would otherwise scan only the documents it already knew)
autosummary_generate = _generate_api()
_generate_notebooks()
_generate_benchmarks()
