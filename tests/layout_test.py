"""The package's shape, from every import statement (function-level ones included):

- stages import one way: ``core`` <- ``sweep``, ``audit`` <- ``outputs`` <- ``cli``; the top-level modules
  (``errors``, ``stopping``, ``progress``, ``guard``) and the ``derive`` package itself are importable by all;
- no cycles;
- imports stand at the top of their module, except the documented lazy boundary (:data:`LAZY`): the CLI's
  per-command imports, ``derive``'s lazily loaded names, and heavy libraries only some commands need.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

import derive

ROOT = Path(derive.__file__).resolve().parent
TOP = {"derive.errors", "derive.stopping", "derive.progress", "derive.guard", "derive.presets"}

#: which stages a stage may import from
ALLOWED = {"core": {"core"}, "sweep": {"sweep", "core"}, "audit": {"audit", "core"}, "fit": {"fit", "core"},
           "outputs": {"outputs", "sweep", "audit", "fit", "core"}, "top": set(), "init": set(),
           "cli": {"core", "sweep", "audit", "fit", "outputs"}}

#: the lazy boundary: function-level imports that are there on purpose, each with its reason
LAZY_MODULES = {
    "derive.cli": "the CLI imports each command's modules when the command runs: `derive --help` and every "
                  "command start without SymPy, so that report and sweep fork their figure process first",
    "derive": "the package's public names load their module on first use (`import derive` loads no SymPy), "
              "and __version__ reads the package metadata (~30 ms) only when asked",
}
LAZY_LIBRARIES = {
    "dask": "a cluster client (~1 s to import): only `derive sweep --workers/--scheduler`",
    "distributed": "the same",
    "pyarrow": "Parquet (~0.2 s): only where a sweep's dataset is written or read",
    "numba": "the compiled loops (its import and the cached loops' load ~0.7 s): only from 200,000 designs",
    "derive.sweep.kernels": "the numba loops (the module compiles them at import): only from 200,000 designs",
    "derive.core.kernels_response": "the frequency response's numba loops (numba's import and their load ~0.8 s): "
                                    "only for large batches (response.COMPILED_MIN, COMPILED_WORK)",
    "scipy": "scipy.optimize (~0.3 s): only for `derive sweep --minimize/--maximize`",
    "nbclient": "the Jupyter kernel client (zmq, tornado; ~0.3 s): only `derive notebook --execute`",
    "jupyter_client": "the same (nbclient's client of derive's own kernel process, derive.outputs.kernel)",
    "derive.core.transient": "pulses, records and PSDs (scipy.signal and scipy.linalg, ~0.9 s to import): only "
                             "for a file with such a variant",
}
#: matplotlib (~0.35 s) only in the figure process: the painter forks before SymPy loads and imports it there
MATPLOTLIB_IN = {"derive.outputs.plots", "derive.outputs.painter"}

#: function-level imports left in modules other changes own (listed in the review): to be moved to the top,
#: then removed from here. (module, imported module)
PENDING: set[tuple[str, str]] = set()  # (module, import) still inside a function, to be moved


@dataclass(frozen=True)
class Import:
    module: str  # the importing module
    target: str  # the imported module (a derive module resolved to its file, else the name as written)
    line: int
    lazy: bool  # inside a function


def _module_name(f: Path) -> str:
    rel = f.relative_to(ROOT.parent).with_suffix("")
    return ".".join(rel.parts[:-1] if rel.parts[-1] == "__init__" else rel.parts)


def _is_module(name: str) -> bool:
    p = ROOT.parent / name.replace(".", "/")
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _imports() -> list[Import]:
    found = []
    for f in sorted(ROOT.rglob("*.py")):
        mod = _module_name(f)
        pkg = mod if f.name == "__init__.py" else mod.rpartition(".")[0]
        tree = ast.parse(f.read_text(encoding="utf-8"))

        def visit(node, lazy: bool) -> None:
            for ch in ast.iter_child_nodes(node):
                if isinstance(ch, ast.Import):
                    found.extend(Import(mod, a.name, ch.lineno, lazy) for a in ch.names)
                elif isinstance(ch, ast.ImportFrom):
                    if ch.level:
                        base = pkg.split(".")[: len(pkg.split(".")) - (ch.level - 1)]
                        target = ".".join(base + ([ch.module] if ch.module else []))
                    else:
                        target = ch.module or ""
                    subs = [f"{target}.{a.name}" for a in ch.names if _is_module(f"{target}.{a.name}")]
                    found.extend(Import(mod, t, ch.lineno, lazy) for t in (subs or [target]))
                visit(ch, lazy or isinstance(ch, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)))

        visit(tree, False)
    return found


def _stage(mod: str) -> str:
    if mod == "derive":
        return "init"
    if mod == "derive.cli":
        return "cli"
    if mod in TOP or mod.split(".")[:2] == ["derive", "presets"]:
        return "top"
    return mod.split(".")[1]


def _ours(name: str) -> bool:
    return name == "derive" or name.startswith("derive.")


def test_every_import_is_read_function_level_ones_included():
    imports = _imports()
    assert any(i.lazy and i.module == "derive.cli" for i in imports)  # the walk reaches into functions
    assert any(not i.lazy and i.module == "derive.sweep.run" and i.target == "derive.guard" for i in imports)


def test_stages_import_one_way():
    bad = [f"{i.module}:{i.line} imports {i.target}" for i in _imports() if _ours(i.target)
           and _stage(i.target) not in ALLOWED[_stage(i.module)] | {"top", "init"}
           and _stage(i.module) != "cli"]
    assert not bad, bad


def test_the_top_level_modules_import_only_each_other():
    bad = [f"{i.module}:{i.line} imports {i.target}" for i in _imports()
           if _stage(i.module) in ("top", "init") and _ours(i.target) and _stage(i.target) not in ("top", "init")]
    assert not bad, bad


@pytest.mark.slow
def test_no_import_cycles():
    graph: dict[str, set[str]] = {}
    for i in _imports():
        if not _ours(i.target) or i.target == i.module:
            continue
        # importing derive.sweep.report runs derive.sweep first: the packages on the way are imported too
        parts = i.target.split(".")
        for k in range(1, len(parts) + 1):
            t = ".".join(parts[:k])
            if t != i.module and not i.module.startswith(t + "."):
                graph.setdefault(i.module, set()).add(t)
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                raise AssertionError("import cycle: " + " -> ".join(path + [m, t]))
            if t not in state:
                visit(t, path + [m])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [])


def _allowed_lazy(i: Import) -> bool:
    if i.module in LAZY_MODULES:
        return True
    head = i.target.split(".")[0]
    if head in LAZY_LIBRARIES or any(i.target == k or i.target.startswith(k + ".") for k in LAZY_LIBRARIES):
        return True
    if head == "matplotlib" and i.module in MATPLOTLIB_IN:
        return True
    return (i.module, i.target) in PENDING or (i.module, head) in PENDING


@pytest.mark.slow
def test_imports_stand_at_the_top_of_their_module():
    bad = [f"{i.module}:{i.line} imports {i.target} inside a function" for i in _imports()
           if i.lazy and not _allowed_lazy(i)]
    assert not bad, bad


def test_the_lazy_boundary_holds_derive_and_the_cli_start_without_sympy():
    """`import derive` and the CLI's start load neither SymPy nor matplotlib nor the sweep's libraries: the
    figure process is forked before SymPy loads (derive.outputs.painter), and `derive --help` stays fast."""
    code = ("import sys, derive, derive.cli\n"
            "heavy = ['sympy', 'matplotlib', 'numpy', 'jinja2', 'pyarrow', 'numba', 'dask', 'scipy', 'flint']\n"
            "print(' '.join(m for m in heavy if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""
    # the figure process's imports (what the CLI loads before forking it) need no SymPy either
    code = ("import sys, derive.outputs.painter\n"
            "print(' '.join(m for m in ['sympy', 'flint', 'jinja2'] if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_the_sweep_package_loads_nothing_heavy_itself():
    """`from derive.sweep import kernels` (the benchmark's measure of numba's start) loads no SymPy."""
    code = "import sys, derive.sweep\nprint(' '.join(m for m in ['sympy', 'pyarrow', 'numba'] if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_no_folder_has_more_than_twenty_modules():
    for d in [ROOT, *[p for p in ROOT.iterdir() if (p / "__init__.py").exists()]]:
        assert len(list(d.glob("*.py"))) <= 20, d  # past that: a new stage subpackage


@pytest.mark.parametrize("old", ["model", "analysis", "figures", "paper"])
def test_the_modules_have_one_name_each(old):
    """The names before the grouping into stages are gone (derive.core.model, not derive.model)."""
    with pytest.raises(ModuleNotFoundError):
        __import__(f"derive.{old}")


def test_every_subpackage_is_installed():
    """A regular install (`pip install .`, as CI does) takes only the packages pyproject.toml lists: the new
    derive.core.transient was missing, and every test importing it failed outside an editable install."""
    import tomllib

    repo = Path(__file__).resolve().parent.parent  # the checkout, wherever derive is installed
    listed = set(tomllib.loads((repo / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(f.parent.relative_to(repo).parts) for f in (repo / "derive").rglob("__init__.py")}
    assert found <= listed, sorted(found - listed)
