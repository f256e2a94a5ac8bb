"""The layers hold: no module imports one of a higher layer (read from the source, by ast).

The layers are the sub-packages of pathbench (``pathbench/<layer>/``), in the order of
:data:`LAYERS` (docs/design.md draws the same tree). Imports inside functions count too.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).parent.parent / "pathbench"

#: the layers, lowest first: the sub-packages of pathbench (a module may import its own
#: layer and those below); the package root's lazy facade and ``__main__`` stand outside
LAYERS: list[str] = [
    "core", "model", "control", "sim", "plots", "campaign", "results",
    "execution", "studies", "longitudinal", "analysis", "report", "cli",
]  # fmt: skip
#: modules of the package root (everything else lives in a layer's folder)
ROOT_MODULES = {"pathbench", "pathbench.__main__"}


def layer_of(module: str) -> int | None:
    """The layer of a dotted module name: its sub-package's place in LAYERS."""
    parts = module.split(".")
    if len(parts) < 2 or parts[0] != "pathbench" or parts[1] not in LAYERS:
        return None
    return LAYERS.index(parts[1])


def test_the_tree_is_the_layers():
    """The folders of pathbench are the layers (and its data folders); its root holds only
    ``__init__.py`` and ``__main__.py``."""
    at_root = sorted(p.name for p in PKG.glob("*.py"))
    assert at_root == ["__init__.py", "__main__.py"]
    folders = {p.name for p in PKG.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert folders == set(LAYERS)


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every pathbench module ``path`` imports, wherever the import is."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module == "pathbench":  # from pathbench import x: x is a module or the root
                for a in node.names:
                    if a.name != "__version__":
                        out.append((node.lineno, f"pathbench.{a.name}"))
            elif node.module.startswith("pathbench."):
                for a in node.names:  # from pathbench.report import plots: the module plots
                    sub = PKG.parent / f"{node.module}.{a.name}".replace(".", "/")
                    is_module = sub.with_suffix(".py").is_file() or sub.is_dir()
                    out.append(
                        (node.lineno, f"{node.module}.{a.name}" if is_module else node.module)
                    )
        elif isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("pathbench.")]
    return out


def test_every_module_has_a_layer():
    names = [module_name(p) for p in PKG.rglob("*.py")]
    missing = [m for m in names if m not in ROOT_MODULES and layer_of(m) is None]
    assert not missing, f"add these modules to LAYERS: {missing}"


def test_no_module_imports_a_higher_layer():
    bad = []
    for path in sorted(PKG.rglob("*.py")):
        mod = module_name(path)
        if mod == "pathbench":  # the lazy facade names everything on demand
            continue
        mine = layer_of(mod)
        for line, target in imports(path):
            theirs = layer_of(target)
            if theirs is not None and mine is not None and theirs > mine:
                bad.append(
                    f"{path.relative_to(PKG.parent)}:{line}: {mod} ({LAYERS[mine]}) imports "
                    f"{target} ({LAYERS[theirs]})"
                )
    assert not bad, "\n".join(bad)


def test_the_checker_sees_a_violation(tmp_path):
    """The test above can fail: a model-layer module importing the runner is caught."""
    f = PKG / "model" / "path.py"
    src = tmp_path / "path.py"
    lazy = "\n\ndef _x():\n    from pathbench.execution.runner import run_campaign\n"
    src.write_text(f.read_text() + lazy)
    found = [t for _, t in imports(src)]
    assert "pathbench.execution.runner" in found
    assert layer_of("pathbench.execution.runner") > layer_of("pathbench.model.path")


def test_import_pathbench_loads_nothing_heavy():
    code = (
        "import sys, pathbench; "
        "heavy = [m for m in ('numpy', 'casadi', 'pandas', 'matplotlib', 'pathbench.sim.loop') "
        "if m in sys.modules]; print(heavy, pathbench.__version__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("[] "), out.stdout
    # and the public names still resolve on first use
    import pathbench

    assert pathbench.RunSpec.__name__ == "RunSpec" and callable(pathbench.simulate)


#: functions allowed to be long, and why (each also says so in a comment at its head)
LONG_FUNCTIONS = {
    "closed_loop": "the simulation hot loop: one flat loop of scalar math, no calls to split",
    "run": "sim/loop_kernel.run, closed_loop's compiled twin, step for step (to compare them)",
}


#: most lines a module may have (formatted by ruff: no lines packed by hand to fit)
MAX_MODULE_LINES = 500
#: ``# fmt: skip`` markers allowed in the package: for tables that read better aligned (and
#: dataclass field lines), not for packing code under the size rule
MAX_FMT_SKIPS = 30


def test_modules_and_functions_stay_small():
    """No module over 500 lines; no function over 80 lines of code (its docstring not
    counted), but for the hot loop."""
    big, long = [], []
    for path in sorted(PKG.rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        if len(text.splitlines()) > MAX_MODULE_LINES:
            big.append(f"{path.name}: {len(text.splitlines())} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                doc = node.body[0] if node.body else None
                if isinstance(doc, ast.Expr) and isinstance(getattr(doc, "value", None),
                                                            ast.Constant):  # fmt: skip
                    n -= doc.end_lineno - doc.lineno + 1
                if n > 80 and node.name not in LONG_FUNCTIONS:
                    long.append(f"{path.name}:{node.lineno} {node.name}: {n} lines")
    assert not big and not long, big + long


def fmt_skips(root: Path) -> dict[str, int]:
    """``# fmt: skip`` markers per module under ``root`` (the comment, not the words in a
    string or docstring)."""
    import io
    import tokenize

    out = {}
    for path in sorted(root.rglob("*.py")):
        with path.open("rb") as f:
            n = sum(
                tok.type == tokenize.COMMENT and tok.string.lstrip("#").strip() == "fmt: skip"
                for tok in tokenize.tokenize(io.BytesIO(f.read()).readline)
            )
        if n:
            out[str(path.relative_to(root.parent))] = n
    return out


def test_few_fmt_skips():
    """The size rule is met by splitting modules, not by packing lines under ``# fmt: skip``."""
    found = fmt_skips(PKG)
    assert sum(found.values()) < MAX_FMT_SKIPS, found


def test_the_fmt_skip_count_sees_markers(tmp_path):
    """The count above can fail: it sees a marker at the end of a line, not the words in a
    string."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "m.py").write_text('x = [1,2]  # fmt: skip\ny = "# fmt: skip"\n')
    assert fmt_skips(pkg) == {"pkg/m.py": 1}
