"""The documentation cannot go stale: the API reference builds from the docstrings without a warning,
every public name has its page, links resolve, and the numbers the README quotes are the measured ones."""

import html
import importlib
import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wmrdyn

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = (ROOT / "README.md").read_text(encoding="utf-8")
BENCHMARKS = (DOCS / "benchmarks.md").read_text(encoding="utf-8")

SRC = ROOT / "src" / "wmrdyn"
# the subpackages documented as a whole, on one page, by their __all__ (their modules are its parts)
WHOLE_SUBPACKAGES = {"symbolic"}


def public_modules():
    """Every public module, as its page is named in docs/api/modules/: ``SUBPACKAGE.MODULE`` (a top-level
    module by its own name, a subpackage of WHOLE_SUBPACKAGES by its name); a name starting with ``_`` is
    private and has no page."""
    found = {p.stem for p in SRC.glob("*.py") if not p.stem.startswith("_")}
    for package in SRC.iterdir():
        if package.name.startswith("_") or not (package / "__init__.py").is_file():
            continue
        if package.name in WHOLE_SUBPACKAGES:
            found.add(package.name)
        else:
            found |= {f"{package.name}.{p.stem}" for p in package.glob("*.py") if not p.stem.startswith("_")}
    return sorted(found)


API_MODULES = public_modules()


def prose(text):
    """Text with its line breaks and runs of spaces made single spaces, for phrase searches."""
    return " ".join(text.split())


# -- the API reference --------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def api_html(tmp_path_factory):
    missing = [name for name in ("sphinx", "numpydoc") if importlib.util.find_spec(name) is None]
    if missing:
        if os.environ.get("CI"):
            pytest.fail(f"{', '.join(missing)} not installed: CI installs .[test], which lists them")
        pytest.skip(f"{', '.join(missing)} not installed (python -m pip install -e '.[test]')")
    tmp = tmp_path_factory.mktemp("api")
    src, out = tmp / "src", tmp / "html"
    shutil.copytree(DOCS / "api", src, ignore=shutil.ignore_patterns("_build", "generated"))  # keep the checkout clean
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q", "-d", str(tmp / "doctrees"),
         str(src), str(out)],
        capture_output=True, text=True, env=env, timeout=600,
    )
    assert proc.returncode == 0, f"sphinx-build failed (warnings are errors):\n{proc.stderr}{proc.stdout}"
    return out


def test_api_reference_builds_without_warnings(api_html):
    assert (api_html / "index.html").is_file()


@pytest.mark.parametrize("name", wmrdyn.__all__)
def test_every_public_name_has_its_page(api_html, name):
    page = api_html / "generated" / f"wmrdyn.{name}.html"
    assert page.is_file(), f"wmrdyn.{name} has no page: list it in docs/api/wmrdyn.rst"
    assert f'id="wmrdyn.{name}"' in page.read_text(encoding="utf-8")


@pytest.mark.parametrize("module", API_MODULES)
def test_every_public_module_has_its_page(api_html, module):
    page = api_html / "modules" / f"{module}.html"
    assert page.is_file()
    text = prose(html.unescape(re.sub(r"<[^>]+>", "", page.read_text(encoding="utf-8")))).replace("\u2019", "'")
    opening = " ".join(importlib.import_module(f"wmrdyn.{module}").__doc__.replace("``", "").split()[:3])
    assert opening in text, f"the page of wmrdyn.{module} does not show its module docstring"


def test_the_reference_lists_every_public_module():
    assert {"engine.protocol", "engine.kernel", "engine.simulate", "model.body", "model.body_dynamics",
            "wheeled.robot_dynamics", "wheeled.fixed_dynamics", "wheeled.steered_dynamics", "symbolic"} <= set(API_MODULES)
    index = (DOCS / "api" / "index.rst").read_text(encoding="utf-8")
    listed = re.findall(r"^\s+modules/([\w.]+)\s*$", index, flags=re.M)
    assert sorted(listed) == API_MODULES, "a new public module needs a page in docs/api/modules/, listed in index.rst"
    pages = sorted(p.stem for p in (DOCS / "api" / "modules").glob("*.rst"))
    assert pages == API_MODULES, "docs/api/modules/ should hold one page per public module, and no other"
    # the index groups the pages by subpackage, one toctree each, captioned with the subpackage's name
    grouped = []
    for caption, body in re.findall(r"^\.\. toctree::\n(?:[ ]+:\w+:.*\n)*?[ ]+:caption: (.*)\n(?:[ ]+:\w+:.*\n)*((?:\n|[ ]+\S.*\n)*)",
                                    index, flags=re.M):
        for module in re.findall(r"^[ ]+modules/([\w.]+)[ ]*$", body, flags=re.M):
            assert caption.startswith(f"wmrdyn.{module.split('.')[0]}:"), f"modules/{module} is listed under {caption!r}"
            grouped.append(module)
    assert sorted(grouped) == API_MODULES, "every module page belongs in its subpackage's toctree"



# -- links and references -------------------------------------------------------------------------------


def slug(heading):
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


DOC_FILES = sorted(DOCS.glob("*.md"))


def test_no_reference_to_files_outside_the_repository():
    for path in [ROOT / "README.md", *DOC_FILES]:
        assert "shared/" not in path.read_text(encoding="utf-8"), f"{path.name} names a file outside the repository"


def test_the_docs_the_readme_names_exist():
    named = set(re.findall(r"docs/[\w./-]+\.md", README))
    assert {"docs/equations.md", "docs/architecture.md", "docs/benchmarks.md"} <= named
    for name in named:
        assert (ROOT / name).is_file(), name


@pytest.mark.parametrize("path", [ROOT / "README.md", *DOC_FILES], ids=lambda p: p.name)
def test_relative_links_and_anchors_resolve(path):
    text = path.read_text(encoding="utf-8")
    anchors = {slug(h) for h in re.findall(r"^#{1,6} (.+)$", text, flags=re.M)}
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        file, _, anchor = target.partition("#")
        if file:
            assert (path.parent / file).exists(), f"{path.name}: broken link {target}"
        elif anchor:
            assert anchor in anchors, f"{path.name}: no heading for #{anchor}"


# -- the numbers the README quotes ------------------------------------------------------------------------


def benchmark_ratio(table_row_start, threads):
    for line in BENCHMARKS.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 4 and cells[0] == table_row_start and cells[1] == str(threads):
            return cells[2], cells[3]
    raise AssertionError(f"docs/benchmarks.md has no row {table_row_start!r} at {threads} threads")


def section(title):
    return README.split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]



def test_speed_ratios_are_those_of_the_benchmarks_and_say_what_is_compared():
    fast = prose(section("Many robots, fast"))
    for kind in ("final state only", "full trajectory"):
        for threads in (1, 2):
            _, ratio = benchmark_ratio(f"wmrdyn simulate_batch, compiled, {kind}", threads)
            assert ratio in fast, f"the README should quote {ratio} ({kind}, {threads} threads)"
    assert "final state" in fast and "full trajectory" in fast
    speed, ratio = benchmark_ratio("wmrdyn.simulate, compiled (returns a Trajectory)", 1)
    assert speed in fast and ratio in fast
    # and no ratio anywhere in the README that the benchmarks do not show
    for quoted in re.findall(r"\b(\d+(?:\.\d+)?x)\b", README):
        assert f"| {quoted} |" in BENCHMARKS, f"README quotes {quoted}, which docs/benchmarks.md does not show"


def relative_residual(scenario, dt):
    options = dict(scenario.simulation_options(), dt=dt)
    traj = wmrdyn.simulate(scenario.robot, **options)
    dT = traj.kinetic_energy[-1] - traj.kinetic_energy[0]
    return abs(dT - traj.work[-1]) / abs(dT)


def test_the_quoted_energy_residuals_are_the_measured_ones():
    from wmrdyn.io.scenario import default_scenario, parse_scenario, template, tomllib

    equations, readme = prose((DOCS / "equations.md").read_text(encoding="utf-8")), prose(README)
    rigid = relative_residual(default_scenario(), 1e-3)
    assert f"{rigid:.1e}" == "2.0e-08"
    assert "2.0e-8 relative for the default scenario at dt = 1e-3" in readme
    assert "differ by 2.0e-8 of the energy change" in readme and "differ by 2.0e-8 of the energy change" in equations
    wheeled = relative_residual(parse_scenario(tomllib.loads(template("differential-drive"))), 1e-3)
    assert f"{wheeled:.1e}" == "2.7e-08"
    assert "2.7e-8 for the `differential-drive` template at dt = 1e-3" in readme
    # what is left is the trapezoid rule's O(dt^2), not the model: halving dt quarters it
    assert 3.8 < rigid / relative_residual(default_scenario(), 5e-4) < 4.2


def test_quick_start_is_two_commands():
    quick = section("Quick start")
    commands = [line for block in re.findall(r"```sh\n(.*?)```", quick, flags=re.S) for line in block.splitlines() if line.strip()]
    assert commands == ["python -m pip install . && wmrdyn simulate", "python -m pip install -e '.[test]' && python -m pytest"]
