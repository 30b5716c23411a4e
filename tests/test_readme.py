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
    """Every ``wmrdyn ...`` command of the README, in its blocks and its inline code, parses (each cut at
    its redirection; the docs' guides are checked alike by tests/test_docs.py)."""
    from wmrdyn.io.cli import build_parser

    parser = build_parser()
    lines = [line for block in blocks("sh") for line in block.splitlines()] + re.findall(r"`(wmrdyn [^`]+)`", README)
    commands = []
    for line in lines:
        for command in line.split("#")[0].split("&&"):
            words = re.split(r"\s[>|]", command.strip(), maxsplit=1)[0].split()
            if words[:1] == ["wmrdyn"]:
                commands.append(words[1:])
    assert ["scenario", "--list"] in commands
    for args in commands:
        parser.parse_args(args)
