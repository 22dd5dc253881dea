"""The shape of the house: the import flow, one writer, small modules and functions.

Data flow one way: readers -> Capture -> pulses -> estimators -> analysis -> report, with the
command line on top. These tests read the package's source (its AST), so a change that
imports against the flow, opens an output file outside the one atomic writer, or grows a
module or a command past its size fails here.
"""

import ast
import re
import os

import pytest

from cli_run import ROOT

PACKAGE = os.path.join(ROOT, "encspeed_cli")

#: The layer of each module (by the first two name parts); imports go to the same or a
#: lower layer. The package's own __init__ (lazy names for notebooks) stands outside.
LAYERS = {
    "errors": 0, "base": 0,
    "capture": 1,
    "io": 2, "signal": 2,
    "estimators": 3,
    "decode": 4, "theory": 4,
    "reference": 5,
    "sim": 6,
    "analysis": 7,
    "report": 8,
    "batch": 9,
    "cli": 10, "__main__": 10,
}
#: Calls that write a file: they must stand inside ``with atomic_output(...)``.
WRITERS = {"savefig", "savemat", "savez", "savez_compressed", "save", "savetxt", "TdmsWriter"}


def modules():
    """(dotted name, path, AST) of every module of the package."""
    out = []
    for folder, _, files in os.walk(PACKAGE):
        for name in sorted(files):
            if name.endswith(".py"):
                path = os.path.join(folder, name)
                rel = os.path.relpath(path, ROOT)[:-3].replace(os.sep, ".")
                rel = rel[: -len(".__init__")] if rel.endswith(".__init__") else rel
                out.append((rel, path, ast.parse(open(path).read())))
    return out


def imports(tree, name):
    """The encspeed_cli modules a module imports (anywhere in it, function level too)."""
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("encspeed_cli")}
        elif isinstance(node, ast.ImportFrom) and node.module and \
                node.module.startswith("encspeed_cli"):
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
    return {m for m in found if m in KNOWN and m != name}


def layer(module):
    parts = module.split(".")
    return LAYERS[parts[1]] if len(parts) > 1 else None


MODULES = modules()
KNOWN = {m for m, _, _ in MODULES}
GRAPH = {m: imports(tree, m) for m, _, tree in MODULES}


def test_the_package_is_read():
    """The checks below see the whole package (so none of them passes on nothing)."""
    assert len(GRAPH) > 30 and "encspeed_cli.cli" in GRAPH and "encspeed_cli.io.matfile" in GRAPH
    assert sum(len(t) for t in GRAPH.values()) > 100


def test_every_module_has_a_layer():
    assert [m for m in GRAPH if m != "encspeed_cli" and layer(m) is None] == []


def test_imports_follow_the_flow():
    against = [(m, t) for m, targets in GRAPH.items() if m != "encspeed_cli"
               for t in targets if t != "encspeed_cli" and layer(t) > layer(m)]
    assert against == []


def test_readers_do_not_import_conditioning_or_estimators():
    readers = [m for m in GRAPH if m.startswith("encspeed_cli.io")]
    assert readers and all(not any(t.split(".")[1] in ("signal", "decode", "reference",
                                                          "estimators", "analysis", "report")
                                   for t in GRAPH[m]) for m in readers)


def test_no_import_cycles():
    state = {}

    def visit(m, path):
        if state.get(m) == "done":
            return
        assert state.get(m) != "open", " -> ".join(path + [m])
        state[m] = "open"
        for t in GRAPH[m]:
            if t != "encspeed_cli" and not m.startswith(t + "."):
                visit(t, path + [m])
        state[m] = "done"

    for m in GRAPH:
        visit(m, [])


def _inside_atomic_output(parents, node):
    """The name bound by the innermost ``with atomic_output(...) as NAME`` around ``node``
    (the temporary path or file the writer must be given), or None outside one."""
    while node in parents:
        node = parents[node]
        if isinstance(node, ast.With):
            for item in node.items:
                call = item.context_expr
                if isinstance(call, ast.Call) and getattr(
                        call.func, "id", getattr(call.func, "attr", "")) == "atomic_output":
                    return getattr(item.optional_vars, "id", "?")
    return None


def _writes(call):
    func = call.func
    name = getattr(func, "attr", getattr(func, "id", ""))
    method = isinstance(func, ast.Attribute)
    if method and (name in WRITERS or (name == "write" and
                                       getattr(func.value, "attr", "") == "wavfile")):
        return True
    mode = call.args[1] if len(call.args) > 1 else next(
        (k.value for k in call.keywords if k.arg == "mode"), None)
    mode = mode.value if isinstance(mode, ast.Constant) else ""
    return name in ("open", "File") and isinstance(mode, str) and any(c in mode for c in "wax+")


def test_every_output_is_opened_through_atomic_output():
    outside = []
    for m, path, tree in modules():
        if m == "encspeed_cli.base.files":
            continue
        parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and _writes(node):
                target = _inside_atomic_output(parents, node)
                given = getattr(node.args[0], "id", None) if node.args else None
                if target is None or given != target:  # outside, or not given the temporary
                    outside.append(f"{m}:{node.lineno}")
    assert outside == []


def test_modules_and_functions_are_small():
    big_modules = [(m, n) for m, path, _ in modules()
                   if (n := len(open(path).read().splitlines())) >= 400]
    big_functions = [(m, node.name, node.end_lineno - node.lineno + 1)
                     for m, _, tree in modules() for node in ast.walk(tree)
                     if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
                     and node.end_lineno - node.lineno + 1 >= 60]
    assert big_modules == [] and big_functions == []


def test_cli_commands_are_thin():
    """Each command is its options over a body of about ten lines (docstring aside)."""
    from encspeed_cli.cli import cli

    bodies = {node.name: node for m, _, tree in modules() if m.startswith("encspeed_cli.cli")
              for node in tree.body if isinstance(node, ast.FunctionDef)}
    long = []
    for name in cli.commands:
        node = bodies[name]
        body = node.body[1:] if isinstance(node.body[0], ast.Expr) else node.body
        lines = body[-1].end_lineno - body[0].lineno + 1
        if lines > 20:
            long.append((name, lines))
    assert long == []


def _tracked():
    """(path, text) of every tracked text file outside CI's own folder."""
    import subprocess

    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if files.returncode != 0:
        pytest.skip("not a git checkout")
    out = []
    for f in files.stdout.split():
        path = os.path.join(ROOT, f)
        if f.startswith(".ci/") or not os.path.isfile(path):
            continue
        try:
            out.append((f, open(path, encoding="utf-8").read()))
        except UnicodeDecodeError:
            continue  # captures and figures
    return out


def test_no_path_leaves_the_repository():
    """A clone is all a reader gets: no relative path in any tracked file climbs out of it."""
    import re

    root = os.path.realpath(ROOT)
    outside = [(f, m) for f, text in _tracked()
               for m in re.findall(r"\.\./[A-Za-z0-9_.\-/]+", text)
               if not os.path.realpath(os.path.join(ROOT, os.path.dirname(f), m))
               .startswith(root + os.sep)]
    assert outside == []


def test_every_document_named_is_in_the_repository():
    """Every ``*.md`` a tracked file names is a tracked file (so no doc cites one that a
    clone does not have)."""
    import re

    tracked = _tracked()
    names = {os.path.basename(f) for f, _ in tracked} | {f for f, _ in tracked}
    named = {m for _, text in tracked for m in re.findall(r"[A-Za-z0-9_/-]*[A-Za-z0-9_-]\.md\b",
                                                            text)}
    assert sorted(m for m in named if m.lstrip("/") not in names
                  and os.path.basename(m) not in names) == []


def test_method_sections_cited_exist():
    """Every ``docs/method.md §N`` a tracked file cites is a section of docs/method.md."""
    import re

    method = open(os.path.join(ROOT, "docs", "method.md")).read()
    sections = set(re.findall(r"^(?:#+ |\*\*)(\d+(?:\.\d+)?)[. ]", method, re.M))
    cited = {c for _, text in _tracked() for c in re.findall(r"method\.md §(\d+(?:\.\d+)?)", text)}
    assert len(sections) > 20 and cited and sorted(cited - sections) == []


def test_help_imports_no_numpy():
    """``encspeed --help`` and every command's help read the method and format tables
    without importing numpy."""
    import subprocess
    import sys

    code = ("import sys\nfrom click.testing import CliRunner\nfrom encspeed_cli.cli import cli\n"
            "for args in [['--help']] + [[c, '--help'] for c in cli.commands]:\n"
            "    assert CliRunner().invoke(cli, args).exit_code == 0\n"
            "print('numpy' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert r.stdout.strip() == "False", r.stderr


#: A private name of a library the package may not use: numpy's, rich's, scipy's, h5py's,
#: matplotlib's, click's (a module or attribute whose name starts with one underscore).
PRIVATE = re.compile(r"\b(?:numpy|np|rich|scipy|h5py|matplotlib|click)(?:\.[A-Za-z]\w*)*"
                     r"\._[A-Za-z]\w*")


def test_no_private_name_of_a_library_is_used():
    """No import of, or attribute access to, a private module or name of numpy, rich, scipy,
    h5py, matplotlib or click (they change without notice between the versions that
    pyproject.toml admits)."""
    found = []
    for name, path, tree in modules():
        for node in ast.walk(tree):
            text = None
            if isinstance(node, ast.ImportFrom) and node.module:
                text = f"{node.module}." + ",".join(a.name for a in node.names)
                if node.module.split(".")[0] in {"numpy", "rich", "scipy", "h5py",
                                                 "matplotlib", "click"} and \
                        any(a.name.startswith("_") for a in node.names):
                    found.append((path, node.lineno, text))
            elif isinstance(node, ast.Import):
                text = ",".join(a.name for a in node.names)
            elif isinstance(node, ast.Attribute):
                text = ast.unparse(node)
            if text and PRIVATE.search(text):
                found.append((path, node.lineno, text))
    assert found == []



def test_the_top_of_the_package_is_its_entry_points():
    """The pipeline's stages are subpackages; beside them stand at most three modules: the
    package itself, ``python -m encspeed_cli`` and the one error every stage raises."""
    top = sorted(f for f in os.listdir(PACKAGE) if f.endswith(".py"))
    stages = sorted(f for f in os.listdir(PACKAGE)
                    if os.path.isfile(os.path.join(PACKAGE, f, "__init__.py")))
    assert top == ["__init__.py", "__main__.py", "errors.py"]
    assert set(stages) == set(LAYERS) - {"errors", "__main__"}


def test_the_readme_layout_names_every_folder():
    """The README's layout section names each stage folder of the package."""
    text = open(os.path.join(ROOT, "README.md")).read()
    layout = text[text.index("## Layout"):]
    folders = [f for f in os.listdir(PACKAGE) if os.path.isdir(os.path.join(PACKAGE, f))
               and f != "__pycache__"]
    assert folders and [f for f in folders if f"  {f}/ " not in layout] == []


def test_lines_are_at_most_100_characters():
    long = [(m, n) for m, path, _ in MODULES
            for n, line in enumerate(open(path).read().splitlines(), 1) if len(line) > 100]
    assert long == []


def test_messages_name_parameters_as_data():
    """No message of the package writes a parameter as text (``give channel=NAME``): each is
    an ``errors.Param``, which the command line renders as its flag and the library as a
    keyword, wherever the message is shown (``info``'s ``analysed none:`` line too)."""
    from encspeed_cli.cli import cli

    named = re.compile(r"\b([a-z][a-z0-9_]*)=(True\b|[A-Z][A-Z_/]*\b|(?=[\s,;:.)]|$))")
    flags = set(cli.flags())
    found = []
    for m, _, tree in MODULES:
        skip = {id(node.body[0].value) for node in ast.walk(tree)  # docstrings
                if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef))
                and node.body and isinstance(node.body[0], ast.Expr)}
        texts = []
        for node in ast.walk(tree):
            if isinstance(node, ast.JoinedStr):  # an f-string: a value stands in as \0
                skip |= {id(v) for v in node.values}
                texts.append((node, "".join(v.value if isinstance(v, ast.Constant) else "\0"
                                            for v in node.values)))
            elif isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                    id(node) not in skip:
                texts.append((node, node.value))
        found += [(m, node.lineno, hit.group(0)) for node, text in texts if id(node) not in skip
                  or isinstance(node, ast.JoinedStr)
                  for hit in named.finditer(text) if hit.group(1) in flags]
    assert found == []
