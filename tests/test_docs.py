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
import sys

import pytest

from cli_run import ROOT, encspeed, encspeed_here

DOCS = ["README.md"] + sorted(os.path.join("docs", f) for f in os.listdir(os.path.join(ROOT, "docs"))
                              if f.endswith(".md"))
FENCE = re.compile(r"^```[^\n]*\n(\$ (?:[A-Z_]+=\S+ )*encspeed .*?)^```", re.S | re.M)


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
    """What the command prints (``NAME=value`` words before ``encspeed`` set its
    environment, as a shell does). In this process, but for a sweep (its worker processes)
    and a command with an environment of its own (a switch that a process reads once), which
    run in a real subprocess."""
    args = shlex.split(command)
    env = dict(os.environ, COLUMNS="132")
    own = False
    while "=" in args[0] and args[0].split("=")[0].isupper():
        name, value = args.pop(0).split("=", 1)
        env[name], own = value, True
    assert args[0] == "encspeed"
    r = (encspeed if own or args[1] == "sweep" else encspeed_here)(*args[1:], cwd=cwd, env=env)
    assert r.returncode == 0, (command, r.stderr)  # an example shows a command that works
    text = r.stdout + r.stderr
    return "\n".join(line.rstrip() for line in text.rstrip("\n").split("\n"))


def normal(text: str) -> str:
    return "\n".join(line.rstrip() for line in text.split("\n"))


#: Docs whose examples are JSON documents (checked below) rather than commands.
JSON_DOCS = {os.path.join("docs", "schemas.md")}


def sections(doc: str) -> list:
    """The titles of the ``## `` sections of ``doc`` that hold examples ("" before the first):
    each section's examples run together, in order, in a folder of their own (an example may
    read what one before it in its section wrote), apart from the other sections'."""
    text = open(os.path.join(ROOT, doc)).read()
    return list(dict.fromkeys(_section_at(text, span[0]) for *_, span in examples(text)))


def _section_at(text: str, at: int) -> str:
    heads = [m for m in re.finditer(r"^## (.*)$", text[:at], re.M)]
    return heads[-1].group(1) if heads else ""


@pytest.mark.parametrize("doc", DOCS)
def test_every_doc_has_its_examples(doc):
    found = examples(open(os.path.join(ROOT, doc)).read())
    assert len(found) >= {"README.md": 8}.get(doc, 0 if doc in JSON_DOCS else 1), \
        "the doc's examples are found"


@pytest.mark.parametrize("doc, section", [(d, s) for d in DOCS for s in sections(d)])
def test_examples_print_what_the_docs_show(doc, section, tmp_path):
    text = open(os.path.join(ROOT, doc)).read()
    found = [e for e in examples(text) if _section_at(text, e[2][0]) == section]
    assert found
    cwd = scratch(tmp_path)
    for command, shown, _ in found:
        assert run(command, cwd) == normal(shown), command


#: The command whose output each JSON example of docs/schemas.md shows, by its schema.
SCHEMA_COMMANDS = {
    "encspeed.estimate/1": "estimate sample_data/capture_5V.mat --pul 160 --dt 1ms --format json",
    "encspeed.bounds/1": "bounds --pul 160 --dt 1ms --speeds 2,5 --format json",
}


def like(shown, real, where="") -> list:
    """Where a JSON example differs from real output. The example may leave things out: keys,
    rows of a list of methods (matched by method), the tail of a list; numbers are shown to 6
    significant digits; a string ending in an ellipsis is a prefix."""
    if isinstance(shown, dict):
        if not isinstance(real, dict):
            return [where]
        return [w for k, v in shown.items() if k != "…"
                for w in (like(v, real[k], f"{where}.{k}") if k in real else [f"{where}.{k}"])]
    if isinstance(shown, list):
        if not isinstance(real, list):
            return [where]
        if shown and all(isinstance(x, dict) and "method" in x for x in shown):
            by = {x.get("method"): x for x in real if isinstance(x, dict)}
            return [w for x in shown for w in like(x, by.get(x["method"], {}),
                                                    f"{where}[{x['method']}]")]
        return [w for i, x in enumerate(shown)
                for w in (like(x, real[i], f"{where}[{i}]") if i < len(real) else [where])]
    if isinstance(shown, str) and shown.endswith("…"):
        return [] if isinstance(real, str) and real.startswith(shown[:-1]) else [where]
    if isinstance(shown, (int, float)) and not isinstance(shown, bool):
        ok = isinstance(real, (int, float)) and abs(real - shown) <= 5e-6 * max(abs(real), 1e-300)
        return [] if ok else [f"{where}: {shown} != {real}"]
    return [] if shown == real else [f"{where}: {shown!r} != {real!r}"]


def test_schema_examples_are_real_output():
    import json

    text = open(os.path.join(ROOT, "docs", "schemas.md")).read()
    blocks = [json.loads(b) for b in re.findall(r"^```json\n(.*?)^```", text, re.S | re.M)]
    checked = 0
    for doc in blocks:
        command = SCHEMA_COMMANDS.get(doc.get("schema"))
        if command:
            r = encspeed_here(*shlex.split(command), cwd=ROOT)
            assert like(doc, json.loads(r.stdout)) == [], command
            checked += 1
        elif "cases" in doc:  # expected.json of sample_data
            real = json.load(open(os.path.join(ROOT, "sample_data", "expected.json")))
            assert like(doc, real) == []
            checked += 1
    assert checked == 3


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


def test_docs_name_every_format_and_method():
    """The README's Inputs table and method.md §7 list every registered extension; the README
    and method.md §2 name every method of the table (a new row fails here until documented)."""
    from encspeed_cli.estimators import METHODS
    from encspeed_cli.io import extensions

    readme = open(os.path.join(ROOT, "README.md")).read()
    method = open(os.path.join(ROOT, "docs", "method.md")).read()
    inputs = readme[readme.index("## Inputs"):readme.index("## Sweeps")]
    section7 = method[method.index("## 7."):method.index("## Sources")]
    section2 = method[method.index("## 2."):method.index("## 3.")]
    assert [e for e in extensions() if f"`{e}`" not in inputs] == []
    assert [e for e in extensions() if e not in section7] == []
    assert [m for m in METHODS if m not in readme or m not in section2] == []
