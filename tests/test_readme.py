"""The README is part of the product: its commands are what CI runs, its example runs as written."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def blocks(lang):
    return re.findall(rf"```{lang}\n(.*?)```", README, flags=re.S)


def test_ci_runs_the_readme_test_command():
    commands = [line.strip() for block in blocks("sh") for line in block.splitlines() if line.strip()]
    test_command = next(c for c in commands if "pytest" in c)
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert test_command in ci.splitlines()


def test_python_examples_run(capsys):
    examples = blocks("python")
    assert len(examples) >= 3
    for example in examples:
        exec(compile(example, "README.md", "exec"), {})
    assert capsys.readouterr().out.strip()


def test_shell_examples_name_real_commands():
    from wmrdyn.io.cli import build_parser

    parser = build_parser()
    for block in blocks("sh"):
        for line in block.splitlines():
            line = line.split("#")[0].strip()
            if line.startswith("wmrdyn "):
                args = line.split()[1:]
                parser.parse_args([a for a in args if not a.startswith(">")])


def test_scenario_example_is_valid():
    from wmrdyn.io.scenario import parse_scenario, tomllib

    (toml,) = blocks("toml")
    parse_scenario(tomllib.loads(toml))
