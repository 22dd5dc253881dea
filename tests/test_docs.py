"""The docs are tested: every ``$ encspeed ...`` example in README.md and docs/*.md is run and
its output compared, and every command and option has help.

An example is a fenced block whose first line starts with ``$ encspeed``; a line ending in a
backslash continues the command; the lines after it, up to the block's end, are what the
command prints (stdout, then stderr). The examples of one file run in order, from a scratch
folder that holds the repository's ``sample_data`` and ``tests`` (so they run as from the
repository root, and what they write stays out of it).

``python tests/test_docs.py --update`` reruns every example and writes the outputs back into
the files (``make docs`` does, and rebuilds the figures).
"""

import os
import re
import shlex
import subprocess
import sys

import pytest

from cli_run import ROOT

DOCS = ["README.md"] + sorted(os.path.join("docs", f) for f in os.listdir(os.path.join(ROOT, "docs"))
                              if f.endswith(".md"))
FENCE = re.compile(r"^```[^\n]*\n(\$ encspeed .*?)^```", re.S | re.M)


def examples(text: str):
    """(command, shown output, span of the output in ``text``) of every example."""
    out = []
    for m in FENCE.finditer(text):
        lines = m.group(1).split("\n")
        command = []
        while lines:
            line = lines.pop(0)
            command.append(line.rstrip("\\").strip())
            if not line.endswith("\\"):
                break
        start = m.start(1) + len("\n".join(m.group(1).split("\n")[:len(command)])) + 1
        out.append((" ".join(command)[2:], "\n".join(lines).rstrip("\n"), (start, m.end(1))))
    return out


def scratch(tmp):
    """A folder that looks like the repository root to the examples."""
    for name in ("sample_data", "tests", "docs"):
        os.symlink(os.path.join(ROOT, name), os.path.join(tmp, name))
    return tmp


def run(command: str, cwd) -> str:
    args = shlex.split(command)
    assert args[0] == "encspeed"
    r = subprocess.run([sys.executable, "-m", "encspeed_cli", *args[1:]], capture_output=True,
                       text=True, cwd=cwd, env=dict(os.environ, COLUMNS="132"))
    text = r.stdout + r.stderr
    return "\n".join(line.rstrip() for line in text.rstrip("\n").split("\n"))


def normal(text: str) -> str:
    return "\n".join(line.rstrip() for line in text.split("\n"))


@pytest.mark.parametrize("doc", DOCS)
def test_examples_print_what_the_docs_show(doc, tmp_path):
    text = open(os.path.join(ROOT, doc)).read()
    found = examples(text)
    if doc == "README.md":
        assert len(found) >= 8, "the README's examples are found"
    cwd = scratch(tmp_path)
    for command, shown, _ in found:
        assert run(command, cwd) == normal(shown), command


def test_every_command_and_option_has_help():
    from encspeed_cli.cli import cli

    assert cli.help
    missing = [(name, None) for name, cmd in cli.commands.items() if not cmd.help]
    missing += [(name, p.name) for name, cmd in cli.commands.items() for p in cmd.params
                if getattr(p, "param_type_name", "") == "option" and not p.help]
    assert missing == []


def test_every_command_is_in_the_readme():
    from encspeed_cli.cli import cli

    readme = open(os.path.join(ROOT, "README.md")).read()
    assert [n for n in cli.commands if f"encspeed {n}" not in readme] == []


def update() -> None:
    """Rerun every example and write its output back into the file."""
    import tempfile

    for doc in DOCS:
        path = os.path.join(ROOT, doc)
        text = open(path).read()
        with tempfile.TemporaryDirectory() as tmp:
            cwd = scratch(tmp)
            pieces, last = [], 0
            for command, _, (start, end) in examples(text):
                pieces += [text[last:start], run(command, cwd) + "\n"]
                last = end
            pieces.append(text[last:])
        new = "".join(pieces)
        if new != text:
            with open(path, "w") as f:
                f.write(new)
            print(f"updated {doc}")


if __name__ == "__main__":
    if sys.argv[1:] == ["--update"]:
        update()
    else:
        sys.exit("usage: python tests/test_docs.py --update")
