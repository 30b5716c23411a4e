"""A Sphinx extension of the wmrdyn site: how the API reference reads the docstrings.

The docstrings write formulas as plain text (indented blocks, ``|P|^2``), which reads best in the source;
this extension renders them as written, reports prose that numpydoc would take for a parameter, leaves
out of a module's page what has its own page as a top-level name, and adds the ``top-level-names``
directive. ``docs/conf.py`` loads it.
"""

import importlib
import re

from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from sphinx.util import logging

import wmrdyn

logger = logging.getLogger(__name__)

# The numpydoc sections whose indentation is structure, not a formula
_STRUCTURAL = {"Parameters", "Other Parameters", "Returns", "Yields", "Receives", "Raises", "Warns", "Attributes", "Methods", "See Also"}
# the sections whose unindented lines must name parameters ("name", "a, b : type")
_NAMED = {"Parameters", "Other Parameters", "Attributes"}
_PARAM_LINE = re.compile(r"^\*{0,2}[A-Za-z_][\w.]*(, \*{0,2}[A-Za-z_][\w.]*)*( : .*)?$")
_WARNED = set()
_LIST_ITEM = re.compile(r"^([-*+] |\d+[.)] |>>>)")


def _plain_text_math(app, what, name, obj, options, lines):
    """Render the docstrings' plain-text mathematics as written, and check the numpydoc sections.

    The docstrings write formulas as indented blocks (``D = [[m, 0, -m y_bc], ...]``, or a first line
    with indented continuation lines) and norms with bars (``|P|^2``), as plain text reads best in the
    source. For reStructuredText such a block becomes a literal block (it would otherwise be reflowed
    into a quotation or a definition list), and a bare ``|`` is escaped (it would start a
    substitution reference). Prose at the left margin of a Parameters or Attributes section would be
    rendered as a parameter: that is reported as a warning. Runs before numpydoc.
    """
    out, section, block = [], None, False
    for i, line in enumerate(lines):
        prev = lines[i - 1] if i else ""
        nxt = lines[i + 1] if i + 1 < len(lines) else ""
        if line.strip() and nxt.strip() and set(nxt.strip()) == {"-"} and not line[0].isspace():
            section = line.strip()
        elif (
            section in _NAMED
            and line.strip()
            and not line[0].isspace()
            and set(line.strip()) != {"-"}
            and not _PARAM_LINE.match(line)
            and (name, line) not in _WARNED
        ):
            _WARNED.add((name, line))  # a docstring is read once per page that shows it
            logger.warning(
                "%s: prose in its %s section would be rendered as a parameter (move it to a Notes section): %r",
                name,
                section,
                line[:60],
                type="wmrdyn",
                subtype="docstring",
            )
        if block and line.strip() and not line[0].isspace():
            block = False
        if not block and section not in _STRUCTURAL and i > 0 and not prev.strip() and line.strip():
            if line[0].isspace() and not _previous_text(lines, i).rstrip().endswith("::"):
                out += ["::", ""]  # an indented formula block
                block = True
            elif not _LIST_ITEM.match(line) and nxt.strip() and nxt[0].isspace() and not set(nxt.strip()) == {"-"}:
                out += ["::", ""]  # a formula whose continuation lines are indented: indent it all
                j = i
                while j < len(lines) and lines[j].strip():
                    lines[j] = "    " + lines[j]
                    j += 1
                line = lines[i]
                block = True
        out.append(line if block else _escape_bars(line))
    lines[:] = out


def _previous_text(lines, i):
    return next((line for line in reversed(lines[:i]) if line.strip()), "")


def _escape_bars(line):
    # escape | outside ``inline literals``
    parts = line.split("``")
    return "``".join(p if k % 2 else p.replace("|", "\\|") for k, p in enumerate(parts))


def _skip_reexported(app, what, name, obj, skip, options):
    """Leave out, on a module's page, what has its own page as a top-level name (documented once)."""
    if what == "module" and name in wmrdyn.__all__ and getattr(wmrdyn, name, None) is obj:
        return True
    if what == "class" and (getattr(obj, "__doc__", None) or "").startswith("Alias for field number"):
        return True  # a NamedTuple's fields: its Attributes section documents them
    return None


class TopLevelNames(Directive):
    """``.. top-level-names:: wmrdyn.MODULE``: a table of the module's members that have a top-level page."""

    required_arguments = 1

    def run(self):
        module = importlib.import_module(self.arguments[0])
        names = [n for n in getattr(module, "__all__", ()) if n in wmrdyn.__all__ and getattr(wmrdyn, n) is getattr(module, n)]
        if not names:
            return []
        lines = ["", ".. rubric:: Defined here, documented as top-level names", "", ".. autosummary::", ""]
        lines += [f"   ~wmrdyn.{n}" for n in names] + [""]
        self.state_machine.insert_input(StringList(lines), self.state_machine.input_lines.source(0))
        return []


def _compile_numpydoc_template_once():
    """numpydoc compiles its docstring template anew for every docstring and signature it renders (about
    1400 times here, a sixth of the build's time): keep the first compile of each template instead. The
    templates are the same files for the whole build, so the pages are the same."""
    import numpydoc.docscrape_sphinx as scrape

    if getattr(scrape.SandboxedEnvironment, "_wmrdyn_once", False):
        return
    compiled = {}

    class OnceEnvironment(scrape.SandboxedEnvironment):
        _wmrdyn_once = True

        def get_template(self, name, *args, **kwargs):
            if name not in compiled:
                compiled[name] = super().get_template(name, *args, **kwargs)
            return compiled[name]

    scrape.SandboxedEnvironment = OnceEnvironment


def setup(app):
    _compile_numpydoc_template_once()
    app.connect("autodoc-skip-member", _skip_reexported)
    app.connect("autodoc-process-docstring", _plain_text_math, priority=400)  # numpydoc's runs at 500
    app.add_directive("top-level-names", TopLevelNames)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
