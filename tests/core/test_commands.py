"""The command layout: every subcommand is one thin module PKG/cli_NAME.py listed in asphalt_dem.cli.COMMANDS,
and no library module imports a command module (docs/dev/where-things-go.md, "A new subcommand")."""
import ast
import importlib.util
from pathlib import Path

from asphalt_dem.cli import COMMANDS

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("asphalt_dem", "rheology", "diagnose", "dem2d", "dem3d", "imaging")


def _is_command_side(path):
    """Command modules and entry points may import command modules; library modules may not."""
    return path.name.startswith(("cli", "_cli")) or path.name in ("__main__.py", "demo.py")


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
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            if _is_command_side(path):
                continue
            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                if isinstance(node, ast.ImportFrom):
                    names = [node.module or ""] + [a.name for a in node.names]
                elif isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                else:
                    continue
                if any(part == "cli" or part.startswith(("cli_", "_cli")) for n in names for part in n.split(".")):
                    bad.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not bad, bad
