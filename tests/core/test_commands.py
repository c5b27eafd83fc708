"""The command layout: every subcommand is one thin module PKG/cli_NAME.py listed in asphalt_dem.cli.COMMANDS,
and no library module (nor a sample other than the command demo) imports a command module
(docs/dev/where-things-go.md, "A new subcommand"); the DEMs do not import imaging (issue #11)."""
import ast
import importlib.util
from pathlib import Path

from asphalt_dem.cli import COMMANDS

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("asphalt_dem", "rheology", "diagnose", "dem2d", "dem3d", "imaging")


def _is_command_side(path):
    """Command modules and entry points may import command modules; library modules may not.
    ``samples/demo.py`` runs the commands a user would type (``make demo``), so it calls the command table."""
    return path.name.startswith(("cli", "_cli")) or path.name == "__main__.py" or path == ROOT / "samples" / "demo.py"


def _imports(path):
    """(line, dotted module names) of every import in a file; a relative import is resolved against its package."""
    pkg = path.relative_to(ROOT).parent.parts
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom):
            base = list(pkg[: len(pkg) - node.level + 1]) if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            yield node.lineno, [mod] + [f"{mod}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            yield node.lineno, [a.name for a in node.names]


def test_every_command_is_a_cli_NAME_module_with_add_arguments_and_run():
    for name, (modname, helptext) in COMMANDS.items():
        assert modname.rsplit(".", 1)[-1] == f"cli_{name}", (name, modname)
        spec = importlib.util.find_spec(modname)
        assert spec is not None and spec.origin, modname
        tree = ast.parse(Path(spec.origin).read_text(encoding="utf-8"))
        defs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
        assert {"add_arguments", "run"} <= defs, (modname, defs)
        assert helptext and "\n" not in helptext


def test_no_library_module_imports_a_command_module():
    bad = []
    for pkg in PACKAGES + ("samples",):
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if _is_command_side(path):
                continue
            for line, names in _imports(path):
                if any(part == "cli" or part.startswith(("cli_", "_cli")) for n in names for part in n.split(".")):
                    bad.append(f"{path.relative_to(ROOT)}:{line}")
    assert not bad, bad


def test_the_dems_do_not_import_imaging():
    """dem2d and dem3d read specimens through asphalt_dem.specimen_io; what turns images or gradations into
    specimens (imaging, imaging.sections) stands above them."""
    bad = [f"{path.relative_to(ROOT)}:{line}"
           for pkg in ("dem2d", "dem3d") for path in sorted((ROOT / pkg).rglob("*.py"))
           for line, names in _imports(path) if any(n.split(".")[0] == "imaging" for n in names)]
    assert not bad, bad
