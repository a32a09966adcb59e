"""The dependency rules of docs/architecture.md, checked on the source, and
each package's public surface."""

import ast
import importlib
import types
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Every solver module, and the numerics elsewhere.
NUMERICS = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "lutgen" / "solvers").glob("*.py")) + [
    "lutgen/table/_tile.py", "lutgen/table/_flags.py", "lutgen/_errors.py",
    "lutserve/policy/_interp.py", "lutserve/policy/_policy.py", "lutserve/sim/_evaluate.py",
    "lutserve/sim/_simulate.py", "lutserve/sim/_simulate3d.py"]
IO_MODULES = {"zarr", "fastapi", "starlette", "uvicorn", "matplotlib", "tomllib", "xarray",
              "dask", "distributed", "lutgen.table._store", "lutgen.table._config",
              "lutgen.table._generate", "lutgen.plotting", "lutserve.policy._table",
              "lutserve.server._app", "lutserve.sim._figures", "lutserve.sim._report", "csv",
              "json", "shutil"}
# Every module of both packages, so that a new one is checked too.
ALL_MODULES = sorted(str(p.relative_to(ROOT)) for pkg in ("lutgen", "lutserve")
                     for p in (ROOT / pkg).rglob("*.py") if "__pycache__" not in p.parts)
# The layers inside lutserve: the policy knows nothing of the analysis or
# the HTTP shell, and the analysis nothing of the HTTP shell.
LUTSERVE_LAYERS = {"lutserve.policy": {"lutserve.sim", "lutserve.server", "lutserve.cli"},
                   "lutserve.sim": {"lutserve.server", "lutserve.cli"}}
# The same inside lutgen: the solvers know nothing of the table, the table
# nothing of the export, and nothing below the command knows the command.
LUTGEN_LAYERS = {"lutgen.solvers": {"lutgen.table", "lutgen.export", "lutgen.cli",
                                    "lutgen.plotting"},
                 "lutgen.table": {"lutgen.export", "lutgen.cli", "lutgen.plotting"},
                 "lutgen.export": {"lutgen.cli", "lutgen.plotting"}}


def _package(path: Path) -> list[str]:
    """The dotted package of a module file: lutserve/sim/robot/_gait.py -> lutserve.sim.robot
    (a file outside the repository counts from its top folder's name)."""
    try:
        parts = list(path.relative_to(ROOT).parts[:-1])
    except ValueError:
        parts = [path.parent.name]
    return parts


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    pkg = _package(path)
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = ".".join(pkg[: len(pkg) - node.level + 1]
                                + ([node.module] if node.module else []))
                names.add(base)
                names.update(f"{base}.{a.name}" for a in node.names)
            else:
                names.add(node.module or "")
                names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def test_numerics_do_no_io():
    for rel in NUMERICS:
        imported = _imports(ROOT / rel)
        bad = {n for n in imported if n in IO_MODULES or n.split(".")[0] in IO_MODULES}
        # the Table data class may be used anywhere; only Policy.open reads a
        # store (through lutserve.policy._table.open_table)
        bad -= {"lutserve.policy._table", "lutserve.policy._table.Table"}
        if rel == "lutserve/policy/_policy.py":
            bad -= {"lutserve.policy._table.open_table"}
        assert not bad, f"{rel} imports {sorted(bad)}"


@pytest.mark.parametrize("rel", ALL_MODULES)
def test_no_private_import_across_packages(rel):
    """lutserve uses lutgen's public surface only (and lutgen never lutserve)."""
    own = rel.split("/")[0]
    for name in _imports(ROOT / rel):
        parts = name.split(".")
        if parts[0] in ("lutgen", "lutserve") and parts[0] != own:
            assert own == "lutserve" and parts[0] == "lutgen", f"{rel} imports {name}"
            assert not any(p.startswith("_") and p != "__version__" for p in parts[1:]), \
                f"{rel} imports the private {name}"


@pytest.mark.parametrize("rel", ALL_MODULES)
def test_sub_package_layers(rel):
    """lutserve.policy imports neither the analysis (sim) nor the HTTP shell
    (server); lutserve.sim does not import the HTTP shell; lutgen's solvers,
    table and export import only the layers below them."""
    dotted = ".".join(_package(ROOT / rel))
    for layer, banned in (LUTSERVE_LAYERS | LUTGEN_LAYERS).items():
        if dotted == layer or dotted.startswith(layer + "."):
            bad = {n for n in _imports(ROOT / rel)
                   if any(n == b or n.startswith(b + ".") for b in banned)}
            assert not bad, f"{rel} imports {sorted(bad)}"


def test_the_layer_test_resolves_relative_imports():
    names = _imports(ROOT / "lutserve" / "sim" / "_figures.py")
    assert "lutserve.sim.robot" in names and "lutserve.policy._table" in names


def test_the_layer_test_sees_private_imports(tmp_path):
    bad = tmp_path / "lutserve" / "x.py"
    bad.parent.mkdir()
    bad.write_text("from lutgen.solvers._solve import as_finite\nimport lutgen.solvers._kernels\n")
    assert {"lutgen.solvers._solve", "lutgen.solvers._kernels"} <= _imports(bad)


@pytest.mark.parametrize("package", ["lutgen", "lutserve", "lutserve.sim", "lutserve.server"])
def test_exported_members(package):
    """``__all__`` is exactly the public names, each one importable, and every
    public module-level name of the package is in it."""
    mod = importlib.import_module(package)
    exported = set(mod.__all__)
    assert len(exported) == len(mod.__all__), "duplicates in __all__"
    for name in exported:
        assert hasattr(mod, name), f"{package}.{name} is in __all__ but missing"
    public = {n for n in vars(mod) if not n.startswith("_")
              and not isinstance(getattr(mod, n), type(mod))}  # submodules aside
    assert public - exported == set(), f"public but not exported: {public - exported}"
    for name in exported - {"__version__"}:
        obj = getattr(mod, name)
        if isinstance(obj, (type, types.FunctionType)):
            assert obj.__doc__, f"{package}.{name} has no docstring"


def test_public_modules_declare_all():
    for name in ("lutgen.cli", "lutgen.plotting", "lutserve.cli"):
        mod = importlib.import_module(name)
        assert mod.__all__ and all(hasattr(mod, n) for n in mod.__all__)


def test_the_solvers_need_only_numpy_and_numba():
    """scripts/run compiles the solvers while the rest of the project
    installs: lutgen and the policy's kernels import with every dependency
    but numpy, numba and lazy-loader missing."""
    import subprocess
    import sys

    code = ("import sys\n"
            "for m in ('zarr', 'scipy', 'tqdm', 'fastapi', 'orjson', 'uvicorn'):\n"
            "    sys.modules[m] = None  # an import of it fails\n"
            "import lutgen, lutgen.solvers._kernels, lutserve.policy._interp\n"
            "print(callable(lutgen.precompile))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT)
    assert out.returncode == 0 and out.stdout.strip() == "True", out.stderr


def test_lutgen_never_imports_lutserve():
    for path in (ROOT / "lutgen").rglob("*.py"):
        assert not any(n.split(".")[0] == "lutserve" for n in _imports(path)), path.name


def test_import_lutserve_loads_no_http_stack():
    """A controller that imports lutserve for Policy does not pay for the
    HTTP shell: FastAPI, pydantic and prometheus come with create_app, zarr
    with the first table opened, numba with the first name that needs it."""
    import subprocess
    import sys

    code = ("import sys, lutserve\n"
            "print(sorted(m for m in ('fastapi', 'pydantic', 'prometheus_client', 'starlette',"
            " 'uvicorn', 'zarr', 'numba') if m in sys.modules))\n"
            "lutserve.create_app\n"
            "print('fastapi' in sys.modules)\n"
            "try:\n    lutserve.no_such_name\nexcept AttributeError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out[0] == "[]", out
    assert out[1] == "True"
    assert "no_such_name" in out[2]  # an AttributeError naming it


def test_import_lutserve_sim_loads_no_simulator_plotting_or_http():
    """The analysis package imports MuJoCo and matplotlib when a call needs
    them, and never the HTTP shell."""
    import subprocess
    import sys

    code = ("import sys, lutserve.sim\n"
            "print(sorted(m for m in ('mujoco', 'matplotlib', 'fastapi', 'PIL')"
            " if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]", out


def test_live_kernels_refuses_an_unknown_approach():
    from lutgen import live_kernels

    assert len(live_kernels(True, "holistic")) == 2 and len(live_kernels(False)) == 2
    with pytest.raises(ValueError, match="approach must be"):
        live_kernels(False, "greedy")
