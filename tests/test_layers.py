"""The dependency rules of docs/architecture.md, checked on the source."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

NUMERICS = ["lutgen/_params.py", "lutgen/_kernels.py", "lutgen/_solve.py", "lutgen/_tile.py",
            "lutserve/_interp.py", "lutserve/_policy.py", "lutserve/_evaluate.py",
            "lutserve/_simulate.py"]
IO_MODULES = {"zarr", "fastapi", "starlette", "uvicorn", "matplotlib", "tomllib", "xarray",
              "dask", "distributed", "lutgen._store", "lutgen._config", "lutgen._generate",
              "lutgen._plot", "lutserve._table", "lutserve._app", "lutserve._figures",
              "lutserve._simulation_report", "csv", "json", "shutil"}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    pkg = path.parent.name
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg + ("." + node.module if node.module else "")
                names.add(base)
                names.update(f"{base}.{a.name}" for a in node.names)
            else:
                names.add(node.module or "")
    return names


def test_numerics_do_no_io():
    for rel in NUMERICS:
        imported = _imports(ROOT / rel)
        bad = {n for n in imported if n in IO_MODULES or n.split(".")[0] in IO_MODULES}
        # the Table data class may be used anywhere; only Policy.open reads a
        # store (through lutserve._table.open_table)
        bad -= {"lutserve._table", "lutserve._table.Table"}
        if rel == "lutserve/_policy.py":
            bad -= {"lutserve._table.open_table"}
        assert not bad, f"{rel} imports {sorted(bad)}"


def test_lutgen_never_imports_lutserve():
    for path in (ROOT / "lutgen").glob("*.py"):
        assert not any(n.split(".")[0] == "lutserve" for n in _imports(path)), path.name
