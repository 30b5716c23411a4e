"""Shared test fixtures: a registry of measured times, reported at the end of every pytest run; the
``slow`` marker of the tests listed in ``tests/slow_tests.txt``.

The tests compile their kernels at LLVM's optimization level 1 (``NUMBA_OPT=1``, unless the environment
sets it), not Numba's default 3: the compiles are the suite's largest cost, level 1 takes about a third
less of it, and the kernels compute the same numbers to the bit (IEEE arithmetic without fast-math is
not changed by the level; ``tests/test_kernels.py`` checks one kernel at both levels). The kernels of
each level are cached apart (the level enters ``wmrdyn.engine.protocol.library_stamp``), so the suite's
never reach a user's process.

The tests run with ``WMRDYN_BACKGROUND_COMPILE=0`` (unless the environment sets it): a test's small job
on ``backend="auto"`` would otherwise start a detached compile of its model's kernel, which competes
with the tests for the cores, for a kernel that most tests never use (a test that needs a kernel
compiles it, once for the session, through the shared kernel folder and its lock). The tests of the
background compile itself set it in the processes they start (``tests/test_first_run.py``).

The tests write Python's bytecode caches (``__pycache__``), Python's default, even where the environment
turns them off with ``PYTHONDONTWRITEBYTECODE``: the processes the suite starts then import the package
compiled once rather than each compiling its source again.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("WMRDYN_BACKGROUND_COMPILE", "0")
os.environ.setdefault("NUMBA_OPT", "1")  # before anything imports Numba, which reads it once
# Python's bytecode caches, even where the environment turns them off (PYTHONDONTWRITEBYTECODE, as in
# many container images): the suite starts about a hundred Python processes (the CLI, the benchmark
# scripts, Dask's workers, fresh caches), each of which would otherwise compile the package's source
# anew, about 0.4 s of CPU apiece
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
sys.dont_write_bytecode = False

_SLOW = Path(__file__).with_name("slow_tests.txt")


def pytest_collection_modifyitems(config, items):
    """Mark ``slow`` the tests of ``slow_tests.txt`` (node ids without their parameters, one a line): the
    ones that compile kernels or run whole pipelines in fresh processes, left out of the quick loop
    ``python -m pytest -m "not slow"`` (CONTRIBUTING.md says how the list is made)."""
    names = {line.strip() for line in _SLOW.read_text(encoding="utf-8").splitlines() if line.strip() and not line.startswith("#")}
    for item in items:
        if item.nodeid.split("[", 1)[0] in names or item.nodeid in names:
            item.add_marker(pytest.mark.slow)


_TIMINGS: list[tuple[str, float]] = []


@pytest.fixture(scope="session")
def record_timing():
    """``record_timing(label, seconds)``: report a measured time in the terminal summary (never assert on it)."""

    def record(label: str, seconds: float) -> None:
        _TIMINGS.append((label, float(seconds)))

    return record


def pytest_terminal_summary(terminalreporter):
    if _TIMINGS:
        terminalreporter.section("wmrdyn timings")
        for label, seconds in _TIMINGS:
            terminalreporter.write_line(f"{label:<50s} {seconds:8.3f} s")


def _mathtext_rows(tex: str) -> list[str]:
    """The rows of an ``align*`` block, rewritten for matplotlib's mathtext (no matrix environments)."""
    import re

    body = tex.strip()
    assert body.startswith(r"\begin{align*}") and body.endswith(r"\end{align*}"), body[:80]
    body = body[len(r"\begin{align*}") : -len(r"\end{align*}")]

    def flatten(match):
        inner = match.group(2).replace("\\\\", r";\;").replace("&", r",\;")
        return rf"\left[{inner}\right]"

    rows = []
    for row in body.split("\\\\\n"):
        row = re.sub(r"\\left\[\\begin\{(matrix)\}(.*?)\\end\{matrix\}\\right\]", flatten, row)
        row = re.sub(r"\\begin\{(bmatrix)\}(.*?)\\end\{bmatrix\}", flatten, row)
        rows.append(row.replace("&", "").strip())
    return rows


@pytest.fixture
def assert_latex_compiles(tmp_path):
    """``assert_latex_compiles(tex)``: ``tex`` (an align* block, % comments allowed) typesets.

    With pdflatex installed the block is compiled in a minimal amsmath document and must give no
    error; in every case each row must also parse with matplotlib's mathtext.
    """
    import shutil
    import subprocess

    from matplotlib.mathtext import MathTextParser

    def check(tex: str) -> None:
        if shutil.which("pdflatex"):
            doc = "\\documentclass{article}\n\\usepackage{amsmath}\n\\begin{document}\n" + tex + "\n\\end{document}\n"
            (tmp_path / "eq.tex").write_text(doc)
            res = subprocess.run(
                ["pdflatex", "-interaction=nonstopmode", "-halt-on-error", "eq.tex"],
                cwd=tmp_path,
                capture_output=True,
                text=True,
                timeout=120,
            )
            assert res.returncode == 0, res.stdout[-3000:]
        parser = MathTextParser("path")
        blocks = [b for b in tex.split(r"\end{align*}") if r"\begin{align*}" in b]
        assert blocks, "no align* block"
        for block in blocks:
            block = block[block.index(r"\begin{align*}") :] + r"\end{align*}"
            for row in _mathtext_rows(block):
                parser.parse(f"${row}$")

    return check
