"""A clean clone with nothing beside it runs everything: no source file reads a path outside the
repository (issue 21.1). Checked statically over every Python file of the tree: string literals
that name the workspace's reference folder, and path joins whose '..' parts climb above the
repository root from where the file lies."""
import ast
import os
import subprocess

from cowtest import ROOT

OUTSIDE_NAMES = ("shared/ref", "shared" + os.sep + "ref", "/work/")
JOINS = {"join", "joinpath", "Path", "PurePath"}


def _python_files():
    out = subprocess.run(["git", "ls-files", "*.py"], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.split()
    return [p for p in out if os.path.isfile(os.path.join(ROOT, p))]


def _docstrings(tree):
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            body = getattr(node, "body", [])
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def _escapes(rel_path, parts):
    """Whether joining ``parts`` (string constants of one join call) onto the directory of the
    file at ``rel_path`` (relative to the repository) leaves the repository."""
    depth = len(os.path.dirname(rel_path).split(os.sep)) if os.path.dirname(rel_path) else 0
    level = depth
    for p in parts:
        for piece in p.replace("\\", "/").split("/"):
            if piece == "..":
                level -= 1
                if level < 0:
                    return True
            elif piece not in ("", "."):
                level += 1
    return False


def _from_this_file(expr):
    """The expression is built from ``__file__`` (a path relative to this source file)."""
    return any(isinstance(n, ast.Name) and n.id == "__file__" for n in ast.walk(expr))


def outside_references(rel_path, source):
    tree = ast.parse(source, rel_path)
    docs = _docstrings(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) \
                and id(node) not in docs:
            if any(n in node.value for n in OUTSIDE_NAMES):
                found.append((node.lineno, node.value[:60]))
        if isinstance(node, ast.Call):
            f = node.func
            name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", "")
            if name in JOINS and node.args and _from_this_file(node.args[0]):
                parts = [a.value for a in node.args
                         if isinstance(a, ast.Constant) and isinstance(a.value, str)]
                if ".." in " ".join(parts).replace("/", " ").split() and _escapes(rel_path, parts):
                    found.append((node.lineno, "/".join(parts)[:60]))
    return found


def test_the_checker_finds_both_kinds():
    src = ('import os\nREF = os.path.join(os.path.dirname(__file__), "..", "..", "..", "..", '
           '"shared", "ref")\nX = "../shared/ref/boileau2015"\n')
    hits = outside_references("src/pkg/test/test_x.py", src)
    assert [h[0] for h in hits] == [2, 3]
    ok = 'import os\nP = os.path.join(os.path.dirname(__file__), "..", "data", "x.csv")\n'
    assert outside_references("src/pkg/test/test_x.py", ok) == []


def test_no_source_file_reads_outside_the_repository():
    bad = []
    me = os.path.relpath(os.path.abspath(__file__), ROOT)    # its strings are the patterns
    for rel in _python_files():
        if rel == me:
            continue
        with open(os.path.join(ROOT, rel), encoding="utf-8") as f:
            src = f.read()
        bad += [f"{rel}:{line}: {text!r}" for line, text in outside_references(rel, src)]
    assert not bad, "paths outside the repository:\n" + "\n".join(bad)


def test_vendored_boileau_cases_carry_their_licence():
    from cow_network.openbf import CASES, case_path

    for case in CASES:
        path = case_path(case)
        assert os.path.isfile(path)
        assert os.path.realpath(path).startswith(os.path.realpath(ROOT))
        folder = os.path.dirname(os.path.dirname(path))
        for name in ("NOTICE", "LICENSE-Apache-2.0.txt"):
            assert os.path.getsize(os.path.join(folder, name)) > 300
