"""A previous commit's engine as an importable package, for benchmarks that time the current engine against it
in the same invocation (bench/dem2d.py, bench/dem3d.py). The files are extracted once from git into the temp
folder (their numba cache stays there); the package shares ``asphalt_dem`` with the current tree."""
from __future__ import annotations

import importlib
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _git(*args):
    return subprocess.run(["git", "-C", str(REPO), *args], capture_output=True, text=True, check=True).stdout


def reference_package(commit, package, files, name):
    """Import ``name``: the modules ``files`` of ``package`` (e.g. ``"dem2d"``) at ``commit``, each a path inside
    the package (``"engine.py"``) or a folder ending in ``/`` (every ``.py`` in it at that commit); files the
    commit lacks are skipped. Returns the imported package, or None where git or the commit is missing."""
    root = Path(tempfile.gettempdir()) / f"asphalt_dem_{name}"
    pkg = root / name
    if not (pkg / "engine.py").exists():
        try:
            present = set(_git("ls-tree", "-r", "--name-only", commit, f"{package}/").split())
            paths = []
            for f in files:
                full = f"{package}/{f}"
                if f.endswith("/"):
                    paths += sorted(p for p in present
                                    if p.startswith(full) and p.endswith(".py") and "/" not in p[len(full):])
                elif full in present:
                    paths.append(full)
            for path in paths:
                dest = pkg / path[len(package) + 1:]
                dest.parent.mkdir(parents=True, exist_ok=True)
                dest.write_text(_git("show", f"{commit}:{path}"))
            (pkg / "__init__.py").write_text(f'"""{package} engine at {commit} (bench reference)."""\n')
        except (OSError, subprocess.CalledProcessError):
            return None
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    return importlib.import_module(name)
