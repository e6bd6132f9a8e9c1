"""The package's shape: stage subpackages whose module-level imports point one way, no cycles, and the
modules' old names (before the grouping) still import, as the very same modules."""
from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import derive

ROOT = Path(derive.__file__).resolve().parent


def _imports() -> dict[str, set[str]]:
    """Module -> the derive modules it imports at module level (function-level imports are lazy by design)."""
    graph: dict[str, set[str]] = {}
    for f in ROOT.rglob("*.py"):
        rel = f.relative_to(ROOT.parent).with_suffix("")
        mod = ".".join(rel.parts[:-1] if rel.parts[-1] == "__init__" else rel.parts)
        pkg = mod if f.name == "__init__.py" else mod.rsplit(".", 1)[0]
        out = graph.setdefault(mod, set())
        for node in ast.parse(f.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.ImportFrom) and node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
                names = [a.name for a in node.names]
                subs = [f"{target}.{n}" for n in names if (ROOT.parent / f"{target}.{n}".replace(".", "/")).with_suffix(".py").exists()]
                out.update(subs or [target])
            elif isinstance(node, ast.Import):
                out.update(a.name for a in node.names if a.name.startswith("derive."))
    return graph


def _stage(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 2 else "top"


def test_stages_import_one_way():
    allowed = {"core": {"core", "top"}, "outputs": {"outputs", "core", "top"}, "audit": {"audit", "core", "top"},
               "sweep": {"sweep", "core", "top"}, "top": {"top"}}
    bad = [(m, t) for m, ts in _imports().items() for t in ts
           if _stage(m) in allowed and _stage(t) not in allowed[_stage(m)] and t != "derive"]
    assert not bad, bad


def test_no_import_cycles():
    graph = _imports()
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for t in graph.get(m, ()):
            if t not in graph or t == m:
                continue
            if state.get(t) == 1:
                raise AssertionError(" -> ".join(path + [m, t]))
            if t not in state:
                visit(t, path + [m])
        state[m] = 2

    for m in graph:
        if m not in state:
            visit(m, [])


def test_no_folder_has_more_than_twenty_modules():
    for d in [ROOT, *[p for p in ROOT.iterdir() if (p / "__init__.py").exists()]]:
        assert len(list(d.glob("*.py"))) <= 20, d  # past that: a new stage subpackage


@pytest.mark.parametrize("old,new", [("model", "core.model"), ("analysis", "core.analysis"),
                                     ("notation", "core.notation"), ("report", "outputs.report"),
                                     ("figures", "outputs.figures"), ("paper", "audit.paper")])
def test_the_old_module_names_are_the_new_modules(old, new):
    assert importlib.import_module(f"derive.{old}") is importlib.import_module(f"derive.{new}")


def test_a_notebook_cell_written_for_the_old_layout_still_runs():
    code = ("import derive\nfrom derive import figures\nfrom derive.model import with_values\n"
            "from derive.solution import steady_state\nfrom derive.paper import table\n"
            "m = with_values(derive.preset('paper'), {'b': 21000.0})\n"
            "print(type(m).__module__, round(float(derive.analyze(m).numeric.char.delta[3])))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["derive.core.model", str(round(21000 / 0.08 + 5000 / 70 + 5000 / 0.08))]
