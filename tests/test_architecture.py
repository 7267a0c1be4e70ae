"""The layout the architecture promises (docs/architecture.md): small modules, no import cycles,
no references to documents outside the repository, no module-level caches."""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
MAX_MODULE_LINES = 500


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted((SRC / "flightval").rglob("*.py")):
        parts = path.relative_to(SRC).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _top_level_imports(name: str, path: Path, known: set[str]) -> set[str]:
    """flightval modules imported at module level (not inside functions or TYPE_CHECKING)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()

    def add(target: str) -> None:
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target and target != name:
            found.add(target)

    for node in tree.body:
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            continue
        for sub in [node] if not isinstance(node, ast.Try) else node.body:
            if isinstance(sub, ast.Import):
                for alias in sub.names:
                    if alias.name.startswith("flightval"):
                        add(alias.name)
            elif isinstance(sub, ast.ImportFrom):
                base = sub.module or ""
                if sub.level:
                    up = package.split(".")[: len(package.split(".")) - sub.level + 1]
                    base = ".".join([*up, base] if base else up)
                if base.startswith("flightval"):
                    for alias in sub.names:
                        full = f"{base}.{alias.name}"
                        add(full if full in known else base)
    return found


def test_no_module_is_over_the_size_limit():
    long = {
        name: n
        for name, path in _modules().items()
        if (n := len(path.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES
    }
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def test_no_import_cycles_between_modules():
    """Module-level imports form a directed acyclic graph (a package's ``__init__`` may
    re-export its submodules; a submodule importing its own package's ``__init__`` would be a
    cycle and is reported)."""
    modules = _modules()
    known = set(modules)
    graph = {name: _top_level_imports(name, path, known) for name, path in modules.items()}
    # A package __init__ that re-exports a submodule is the package's face, not a dependency of
    # the submodule on the package: drop edges from a package to its own submodules.
    for name, deps in graph.items():
        if modules[name].name == "__init__.py":
            graph[name] = {d for d in deps if not d.startswith(name + ".")}
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for dep in sorted(graph[node]):
            if state.get(dep) == 1:
                cycles.append([*stack[stack.index(dep) :], dep])
            elif dep not in state:
                visit(dep, stack)
        stack.pop()
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [])
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


#: Markdown names that are files a run writes, not documents to cite.
WRITTEN_BY_RUNS = {"report.md"}


def test_sources_and_docs_cite_only_this_repository():
    """Every Markdown document the code, tests and docs point at is a file of this repository
    (a path from the root or from the citing file, or a document's own name), and no reference
    climbs out of the repository."""
    docs = {p.name for p in ROOT.rglob("*.md") if ".git" not in p.parts}
    ref = re.compile(r"[A-Za-z0-9_./-]*[A-Za-z0-9_-]+\.md\b")
    files = [*SRC.rglob("*.py"), *(ROOT / "tests").glob("*.py"), *(ROOT / "docs").glob("*.md")]
    files.append(ROOT / "README.md")
    bad = []
    for path in files:
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for name in ref.findall(line):
                if name in WRITTEN_BY_RUNS:
                    continue
                found = (
                    (ROOT / name).is_file()
                    or (path.parent / name).resolve().is_file()
                    or ("/" not in name and name in docs)
                )
                inside = ROOT in (path.parent / name).resolve().parents
                if not found or not inside:
                    bad.append(f"{path.relative_to(ROOT)}:{i}: {name}")
    assert not bad, bad


#: The one module-level handle allowed: a worker process's own ModelSession, set by the pool
#: initializer (tasks sent to a process pool or Dask cannot be handed an object), living until
#: the worker process exits (``flightval.models.session``).
ALLOWED_PROCESS_STATE = {"flightval.models.session._WORKER"}


def test_no_module_level_caches():
    """No module keeps results between calls in a global dict or list it fills (caches are
    owned by ``flightval.models.session.ModelSession`` and passed in)."""
    offenders = []
    for name, path in _modules().items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        globals_written = {
            n for node in ast.walk(tree) if isinstance(node, ast.Global) for n in node.names
        }
        for node in tree.body:
            targets = []
            if isinstance(node, ast.Assign):
                targets = [t.id for t in node.targets if isinstance(t, ast.Name)]
                value = node.value
            elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
                targets, value = [node.target.id], node.value
            else:
                continue
            empty = isinstance(value, (ast.Dict, ast.List, ast.Set)) and not getattr(
                value, "keys", getattr(value, "elts", None)
            )
            empty = empty or (
                isinstance(value, ast.Call)
                and ast.unparse(value.func) in {"dict", "list", "set"}
                and not value.args
            )
            for t in targets:
                if (empty or t in globals_written) and f"{name}.{t}" not in ALLOWED_PROCESS_STATE:
                    offenders.append(f"{name}.{t}")
    assert not offenders, offenders
