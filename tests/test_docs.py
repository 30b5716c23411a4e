"""The documentation cannot go stale: the site (guides, tutorial, gallery, API reference) builds without a
warning, every guide, example, public name and module has its page, the guides' examples and commands run,
links resolve, and the numbers the README and the guides quote are the measured ones."""

import argparse
import html
import importlib
import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import wmrdyn

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
README = (ROOT / "README.md").read_text(encoding="utf-8")
BENCHMARKS = (DOCS / "benchmarks.md").read_text(encoding="utf-8")

SRC = ROOT / "src" / "wmrdyn"
# the subpackages documented as a whole, on one page, by their __all__ (their modules are its parts)
WHOLE_SUBPACKAGES = {"symbolic", "identification"}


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


# -- the site -----------------------------------------------------------------------------------------

EXAMPLES = sorted((ROOT / "examples").glob("plot_*.py"))
SITE_NEEDS = ("sphinx", "numpydoc", "myst_parser", "sphinx_gallery")


def build_site(tmp: Path) -> Path:
    """Build the whole site (guides, tutorial, gallery, API reference) from a copy of the checkout's
    ``docs/`` and ``examples/`` in ``tmp``, warnings as errors; the HTML folder.

    A copy, so that the checkout stays clean (sphinx-gallery writes ``docs/auto_examples/``, autosummary
    ``docs/api/generated/``) and builds running side by side do not meet. The folders keep their places
    relative to each other, as ``docs/conf.py`` and the guides' links expect them. In one process: Sphinx's
    ``-j auto`` took more time here, not less (the forked readers cost more than they share out on a
    loaded 2-core machine)."""
    for name in ("docs", "examples"):
        shutil.copytree(ROOT / name, tmp / name, ignore=shutil.ignore_patterns("_build", "generated", "auto_examples", "__pycache__"))
    for name in ("CHANGELOG.md", "CONTRIBUTING.md"):  # included by docs/changelog.md and docs/contributing.md
        shutil.copy(ROOT / name, tmp / name)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]), MPLBACKEND="Agg")
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q", "-d", str(tmp / "doctrees"), str(tmp / "docs"),
         str(tmp / "html")],
        capture_output=True, text=True, env=env, timeout=600, cwd=tmp,
    )  # fmt: skip
    assert proc.returncode == 0, f"sphinx-build failed (warnings are errors):\n{proc.stderr}{proc.stdout}"
    return tmp / "html"


def page_text(page: Path) -> str:
    return prose(html.unescape(re.sub(r"<[^>]+>", "", page.read_text(encoding="utf-8")))).replace("\u2019", "'")


def test_the_site_builds_without_warnings_with_every_page(tmp_path):
    """One build of the whole site (python -m sphinx -W -b html docs docs/_build/html), then every page it
    must hold: each guide, each gallery example with its figure, each public name and module of the API
    reference. One test, so that the suite builds the site once (a fixture shared by several tests would
    build it once in each pytest-xdist worker that runs one of them)."""
    missing = [name for name in SITE_NEEDS if importlib.util.find_spec(name) is None]
    if missing:
        if os.environ.get("CI"):
            pytest.fail(f"{', '.join(missing)} not installed: CI installs .[test], which lists them")
        pytest.skip(f"{', '.join(missing)} not installed (python -m pip install -e '.[docs]')")
    site = build_site(tmp_path)
    assert (site / "index.html").is_file()
    # the guides, and the tutorial, each a page of the site
    for guide in DOC_FILES:
        assert (site / f"{guide.stem}.html").is_file(), f"docs/{guide.name} is not on the site: list it in docs/index.md"
    assert "Where next" in page_text(site / "getting-started.html")
    # the gallery: every example ran, and its page shows its figure
    gallery = site / "auto_examples"
    for example in EXAMPLES:
        page = gallery / f"{example.stem}.html"
        assert page.is_file(), f"examples/{example.name} has no gallery page"
        assert f"sphx_glr_{example.stem}_001.png" in page.read_text(encoding="utf-8"), f"examples/{example.name} draws no figure"
        assert (site / "_images" / f"sphx_glr_{example.stem}_001.png").stat().st_size > 1000
    index = (gallery / "index.html").read_text(encoding="utf-8")
    for example in EXAMPLES:
        assert f"{example.stem}.html" in index, f"the gallery's index does not show examples/{example.name}"
    # the API reference: a page per public name, showing its object, and a page per public module, showing
    # the opening of its docstring
    api = site / "api"
    no_page = [name for name in wmrdyn.__all__ if not (api / "generated" / f"wmrdyn.{name}.html").is_file()]
    assert not no_page, f"wmrdyn.{no_page[0]} has no page: list it in docs/api/wmrdyn.rst"
    for name in wmrdyn.__all__:
        assert f'id="wmrdyn.{name}"' in (api / "generated" / f"wmrdyn.{name}.html").read_text(encoding="utf-8"), name
    for module in API_MODULES:
        page = api / "modules" / f"{module}.html"
        assert page.is_file(), f"wmrdyn.{module} has no page in docs/api/modules/"
        opening = " ".join(importlib.import_module(f"wmrdyn.{module}").__doc__.replace("``", "").split()[:3])
        assert opening in page_text(page), f"the page of wmrdyn.{module} does not show its module docstring"


def test_every_example_is_a_gallery_example():
    """examples/ holds the gallery: plot_*.py files, each opening with a docstring whose first line is a
    title underlined with "=" (sphinx-gallery's form), each in the gallery's order, each saying why it
    runs on the NumPy twin where it picks a backend."""
    sys.path.insert(0, str(DOCS / "_ext"))
    try:
        from gallery_order import ORDER
    finally:
        sys.path.remove(str(DOCS / "_ext"))
    assert EXAMPLES and (ROOT / "examples" / "GALLERY_HEADER.rst").is_file()
    assert sorted(ORDER) == sorted(p.name for p in EXAMPLES), "docs/_ext/gallery_order.py lists the examples in their order"
    for example in EXAMPLES:
        text = example.read_text(encoding="utf-8")
        title = re.match(r'"""\n(.+)\n(=+)\n', text)
        assert title and len(title.group(2)) == len(title.group(1)), f"{example.name}: a docstring title underlined with '='"
        if 'backend="numpy"' in text:
            assert "twin" in text, f"{example.name}: say in a comment why it runs on the NumPy twin"


def test_the_reference_lists_every_public_module():
    assert {
        "engine.protocol",
        "engine.kernel",
        "engine.simulate",
        "model.body",
        "model.body_dynamics",
        "wheeled.robot_dynamics",
        "wheeled.fixed_dynamics",
        "wheeled.steered_dynamics",
        "symbolic",
    } <= set(API_MODULES)
    index = (DOCS / "api" / "index.rst").read_text(encoding="utf-8")
    listed = re.findall(r"^\s+modules/([\w.]+)\s*$", index, flags=re.M)
    assert sorted(listed) == API_MODULES, "a new public module needs a page in docs/api/modules/, listed in index.rst"
    pages = sorted(p.stem for p in (DOCS / "api" / "modules").glob("*.rst"))
    assert pages == API_MODULES, "docs/api/modules/ should hold one page per public module, and no other"
    # the index groups the pages by subpackage, one toctree each, captioned with the subpackage's name
    grouped = []
    for caption, body in re.findall(
        r"^\.\. toctree::\n(?:[ ]+:\w+:.*\n)*?[ ]+:caption: (.*)\n(?:[ ]+:\w+:.*\n)*((?:\n|[ ]+\S.*\n)*)", index, flags=re.M
    ):
        for module in re.findall(r"^[ ]+modules/([\w.]+)[ ]*$", body, flags=re.M):
            assert caption.startswith(f"wmrdyn.{module.split('.')[0]}:"), f"modules/{module} is listed under {caption!r}"
            grouped.append(module)
    assert sorted(grouped) == API_MODULES, "every module page belongs in its subpackage's toctree"


# -- the guides' examples -------------------------------------------------------------------------------

# the guides whose Python blocks no other test runs (the README's examples were moved there); a page's
# blocks run one after the other in one namespace, as in one session
RUN_GUIDES = ("getting-started.md", "cli.md", "wheeled.md", "controllers.md")


def blocks(text, lang):
    return re.findall(rf"```{lang}\n(.*?)```", text, flags=re.S)


def wmrdyn_commands(text):
    """The ``wmrdyn ...`` commands of a page's ``sh`` blocks and inline code, as argument lists: each line
    cut at its comment, split at ``&&``, and each command cut at a redirection or a pipe."""
    lines = [line for block in blocks(text, "sh") for line in block.splitlines()]
    lines += re.findall(r"`(wmrdyn [^`]+)`", text)
    for line in lines:
        for command in line.split("#")[0].split("&&"):
            words = re.split(r"\s[>|]", command.strip(), maxsplit=1)[0].split()
            if words[:1] == ["wmrdyn"] and len(words) > 1 and not words[1].isupper() and "[" not in command:
                yield words[1:]  # not a synopsis (wmrdyn COMMAND, [--out DIR])


@pytest.mark.parametrize("name", RUN_GUIDES)
def test_the_guides_python_examples_run(name, tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    examples = blocks((DOCS / name).read_text(encoding="utf-8"), "python")
    assert examples, f"docs/{name} has no Python example"
    monkeypatch.chdir(tmp_path)  # what they write (a figure) lands here
    namespace = {"__name__": "__main__"}
    try:
        for example in examples:
            exec(compile(example, f"docs/{name}", "exec"), namespace)
    finally:
        plt.close("all")


@pytest.mark.parametrize("name", ["getting-started.md", "cli.md", "wheeled.md"])
def test_the_guides_commands_are_real(name):
    from wmrdyn.io.cli import build_parser

    parser = build_parser()
    commands = list(wmrdyn_commands((DOCS / name).read_text(encoding="utf-8")))
    assert commands
    names = next(a.choices for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for args in commands:
        if len(args) == 1 and args[0] in names:
            continue  # a command named in the prose (`wmrdyn inspect`)
        args = [a if not a.isupper() else "x.toml" for a in args]  # a placeholder in capitals (LOG, DIR) stands for a file
        if "--help" in args or "--version" in args:
            with pytest.raises(SystemExit) as exit:
                parser.parse_args(args)
            assert exit.value.code == 0, args
        else:
            parser.parse_args(args)


def test_the_scenario_file_of_the_command_line_guide_is_valid():
    from wmrdyn.io.scenario import parse_scenario, tomllib

    text = (DOCS / "cli.md").read_text(encoding="utf-8")
    (scenario,) = blocks(section("Scenario files", text), "toml")
    parse_scenario(tomllib.loads(scenario))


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
    assert {"docs/equations.md", "docs/architecture.md", "docs/benchmarks.md", "docs/getting-started.md"} <= named
    for name in named:
        assert (ROOT / name).is_file(), name
    # the README links to every guide of the site's toctrees but the development pages it links itself
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    on_site = set(re.findall(r"^([\w-]+)$", index, flags=re.M)) - {"contributing", "changelog"}
    assert {f"docs/{name}.md" for name in on_site} <= named, "the README's links should reach every guide"
    assert "examples/" in README and "docs/api/index.rst" in README and "CHANGELOG.md" in README


def test_the_readme_is_a_front_page():
    """At most about 6 KB: what it is and for whom, the two commands, three examples, one table, one line
    of numbers, links. The rest lives in the guides."""
    assert len(README.encode("utf-8")) <= 6144, f"README.md is {len(README.encode())} bytes: move the detail into docs/"
    headings = re.findall(r"^## (.+)$", README, flags=re.M)
    assert headings == ["Quick start", "Three examples", "Against MuJoCo, Pinocchio and CommonRoad", "Documentation"], headings
    table = section("Against MuJoCo, Pinocchio and CommonRoad")
    assert re.search(r"^\| +\| wmrdyn \| MuJoCo \| Pinocchio \| CommonRoad \|$", table, flags=re.M)
    assert "python -m sphinx -W -b html docs docs/_build/html" in README  # the site, built locally
    assert "docs/_build" in (ROOT / ".gitignore").read_text(encoding="utf-8")


def test_the_readme_names_every_template():
    """The templates of wmrdyn scenario (src/wmrdyn/data/examples/), all of them, in the README and in the
    command line's guide."""
    from wmrdyn.io.scenario import TEMPLATES

    names = set(TEMPLATES)
    assert names == {p.stem for p in (SRC / "data" / "examples").glob("*.toml")}
    assert "skid-steer" in names
    quick, cli = prose(section("Quick start")), prose((DOCS / "cli.md").read_text(encoding="utf-8"))
    for name in names:
        assert f"`{name}`" in quick, f"the README's list of templates omits {name}"
        assert f"`{name}`" in cli, f"docs/cli.md's list of templates omits {name}"


@pytest.mark.parametrize("path", [ROOT / "README.md", *DOC_FILES], ids=lambda p: p.name)
def test_relative_links_and_anchors_resolve(path):
    text = path.read_text(encoding="utf-8")
    anchors = {slug(h) for h in re.findall(r"^#{1,6} (.+)$", text, flags=re.M)}
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        file, _, anchor = target.partition("#")
        if file.startswith("auto_examples/") and path.parent == DOCS:
            continue  # the gallery's pages, which the site's build generates from examples/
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


def section(title, text=README):
    return text.split(f"## {title}\n", 1)[1].split("\n## ", 1)[0]


def test_the_readme_headline_numbers_are_the_benchmarks():
    numbers = prose(README.split("**Numbers**", 1)[1].split("\n\n", 1)[0])
    _, final = benchmark_ratio("wmrdyn simulate_batch, compiled, final state only", 1)
    _, full = benchmark_ratio("wmrdyn simulate_batch, compiled, full trajectory", 1)
    speed, ratio = benchmark_ratio("wmrdyn.simulate, compiled (returns a Trajectory)", 1)
    assert f"{final} the robot-steps per second of `mujoco.rollout` (final state only; {full} saving the full trajectory)" in numbers
    assert f"one robot at {speed} robot-steps/s ({ratio} MuJoCo's `mj_step` loop)" in numbers
    assert "[docs/benchmarks.md](docs/benchmarks.md)" in numbers
    # and no ratio anywhere in the README that the benchmarks do not show
    for quoted in re.findall(r"\b(\d+(?:\.\d+)?x)\b", README):
        assert f"| {quoted} |" in BENCHMARKS, f"README quotes {quoted}, which docs/benchmarks.md does not show"


def test_speed_ratios_are_those_of_the_benchmarks_and_say_what_is_compared():
    """docs/batch.md's "How fast": the README's former section, every ratio from docs/benchmarks.md."""
    fast = prose(section("How fast", (DOCS / "batch.md").read_text(encoding="utf-8")))
    for kind in ("final state only", "full trajectory"):
        for threads in (1, 2):
            _, ratio = benchmark_ratio(f"wmrdyn simulate_batch, compiled, {kind}", threads)
            assert ratio in fast, f"docs/batch.md should quote {ratio} ({kind}, {threads} threads)"
    assert "final state" in fast and "full trajectory" in fast
    speed, ratio = benchmark_ratio("wmrdyn.simulate, compiled (returns a Trajectory)", 1)
    assert speed in fast and ratio in fast
    for quoted in re.findall(r"\b(\d+(?:\.\d+)?x)\b", fast):
        assert f"| {quoted} |" in BENCHMARKS, f"docs/batch.md quotes {quoted}, which docs/benchmarks.md does not show"
    controllers = prose((DOCS / "controllers.md").read_text(encoding="utf-8"))
    assert "702x the same controller as a Python callable" in controllers and "| 702x |" in BENCHMARKS


def relative_residual(scenario, dt):
    options = dict(scenario.simulation_options(), dt=dt)
    traj = wmrdyn.simulate(scenario.robot, **options)
    dT = traj.kinetic_energy[-1] - traj.kinetic_energy[0]
    return abs(dT - traj.work[-1]) / abs(dT)


def test_the_quoted_energy_residuals_are_the_measured_ones():
    from wmrdyn.io.scenario import default_scenario, parse_scenario, template, tomllib

    equations, readme = prose((DOCS / "equations.md").read_text(encoding="utf-8")), prose(README)
    tutorial = prose((DOCS / "getting-started.md").read_text(encoding="utf-8"))
    rigid = relative_residual(default_scenario(), 1e-3)
    assert f"{rigid:.1e}" == "2.0e-08"
    assert "2.0e-8 relative for the default scenario at dt = 1e-3" in readme
    assert "2.0e-8 relative for the default scenario at dt = 1e-3" in equations
    assert "equal, to 2.0e-8 of the change" in readme  # its first example is the default scenario
    assert "differ by 2.0e-8 of the energy change" in tutorial and "differ by 2.0e-8 of the energy change" in equations
    wheeled = relative_residual(parse_scenario(tomllib.loads(template("differential-drive"))), 1e-3)
    assert f"{wheeled:.1e}" == "2.7e-08"
    assert "2.7e-8 for the `differential-drive` template at dt = 1e-3" in equations
    # what is left is the trapezoid rule's O(dt^2), not the model: halving dt quarters it
    assert 3.8 < rigid / relative_residual(default_scenario(), 5e-4) < 4.2


def test_quick_start_is_two_commands():
    quick = section("Quick start")
    commands = [line for block in re.findall(r"```sh\n(.*?)```", quick, flags=re.S) for line in block.splitlines() if line.strip()]
    assert commands == ["python -m pip install . && wmrdyn simulate", "python -m pip install -e '.[test]' && python -m pytest"]
