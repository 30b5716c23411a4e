"""The version: one number, wmrdyn.__version__, which the package metadata, `wmrdyn --version` and the
newest release of CHANGELOG.md (Keep a Changelog, semantic versioning) all say."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

import wmrdyn

ROOT = Path(__file__).resolve().parents[1]
CHANGELOG = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
SEMVER = r"(0|[1-9]\d*)\.(0|[1-9]\d*)\.(0|[1-9]\d*)"
RELEASE = re.compile(rf"^## \[({SEMVER})\] - (\d{{4}}-\d{{2}}-\d{{2}})$", flags=re.M)


def test_the_version_is_semantic_and_the_changelogs_newest_release():
    assert re.fullmatch(SEMVER, wmrdyn.__version__), wmrdyn.__version__
    releases = RELEASE.findall(CHANGELOG)
    assert releases, "CHANGELOG.md: no '## [X.Y.Z] - YYYY-MM-DD' heading"
    assert releases[0][0] == wmrdyn.__version__, "the newest release of CHANGELOG.md is wmrdyn.__version__"


def test_the_package_metadata_takes_the_version_from_the_package():
    from wmrdyn.io.scenario import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" not in config["project"], "pyproject.toml: no second version number"
    assert "version" in config["project"]["dynamic"]
    assert config["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "wmrdyn.__version__"}


def test_wmrdyn_version_prints_it(capsys):
    from wmrdyn.io.cli import build_parser

    with pytest.raises(SystemExit) as exit:
        build_parser().parse_args(["--version"])
    assert exit.value.code == 0
    assert capsys.readouterr().out.strip() == f"wmrdyn {wmrdyn.__version__}"
    # and the command itself (the package's entry point, a fresh process)
    run = subprocess.run([sys.executable, "-m", "wmrdyn", "--version"], capture_output=True, text=True, timeout=60,
                         cwd=ROOT, env={"PYTHONPATH": str(ROOT / "src"), "PATH": ""})  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == f"wmrdyn {wmrdyn.__version__}"


def test_the_changelog_keeps_a_changelogs_form():
    """Newest first: Unreleased, then releases of falling versions and dates; each with sections of the six
    kinds only (Added, Changed, Deprecated, Removed, Fixed, Security)."""
    assert CHANGELOG.startswith("# Changelog\n")
    headings = re.findall(r"^## (.+)$", CHANGELOG, flags=re.M)
    assert headings[0] == "[Unreleased]"
    releases = RELEASE.findall(CHANGELOG)
    assert len(releases) == len(headings) - 1, "every other heading is a release: ## [X.Y.Z] - YYYY-MM-DD"
    versions = [tuple(int(p) for p in r[1:4]) for r in releases]
    assert versions == sorted(versions, reverse=True) and len(set(versions)) == len(versions)
    dates = [r[4] for r in releases]
    assert dates == sorted(dates, reverse=True)
    kinds = set(re.findall(r"^### (.+)$", CHANGELOG, flags=re.M))
    assert kinds <= {"Added", "Changed", "Deprecated", "Removed", "Fixed", "Security"}, kinds
