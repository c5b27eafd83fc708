"""A content-addressed cache of DEM runs: one JSON file per (specimen, resolved parameters, test settings, code).

The *content key* (:func:`run_key`) is the SHA-256 of the specimen's content hash, the resolved parameter set and
the test settings (canonical JSON) plus :data:`VERSION` (bumped when a run's meaning changes) and the meaning
versions of the contact laws the parameter set uses (:data:`LAW_VERSIONS`). The *code version*
(:func:`code_version`) is a fingerprint of the source bytes of the code that turns such a job into a result
(:data:`ENGINE_MODULES`, :data:`RUN_MODULES`) and of the versions of the libraries it imports: an entry is stored as ``DIR/kk/KEY/CODE.json`` and found only by
the code that made it, so upgrading asphalt-dem or fixing a contact law never replays a stale run. An entry
written before code versions existed (``DIR/kk/KEY.json``, or one without ``code_version``) is a miss.

A rerun is free and an interrupted calibration or diagnosis resumes where it stopped: every finished run is
written (atomically) as soon as it comes back. Refused runs (blow-up, unstable step) are cached too, with their
reason.

The escape for a developer who *knows* a change does not alter any run's result (a comment, a refactor):
``ASPHALT_DEM_CACHE_CODE=ignore`` reuses an entry whatever code made it (:func:`code_policy`); it is printed on
stderr and recorded in the output JSON (``code_version.cache_code``, with the runs so reused).
"""
from __future__ import annotations

import ast
import hashlib
import importlib.util
import json
import os
import sys
from pathlib import Path

from asphalt_dem.fileio import write_json

#: cache format/meaning version: part of every key
VERSION = "dem-run-1"
#: meaning versions of single contact laws: a run whose parameter set uses the law (a class's ``softening``)
#: gets the law's version in its key. The code version already misses every run after any change of the law's
#: source; this stays for a change under ``ASPHALT_DEM_CACHE_CODE=ignore`` that alters one law's runs only (bump
#: it and the law's runs are made anew while every other run is reused).
#: bridging-2 (2026-12-17): a closed crack that slips past the knee breaks; bridging-3: a crack past the knee that
#: closes breaks and becomes the frictional contact
LAW_VERSIONS = {"bridging": "bridging-3"}
#: settings that only say where a specimen came from, not what runs
_NOT_KEYED = ("source",)


def _law_versions(params):
    classes = params.get("classes", {}) if isinstance(params, dict) else {}
    used = {c.get("softening") for c in classes.values() if isinstance(c, dict)}
    return [LAW_VERSIONS[k] for k in sorted(k for k in used if k in LAW_VERSIONS)]


def _canon(o):
    return json.dumps(o, sort_keys=True, separators=(",", ":"), default=lambda x: float(x))


def run_key(spec_hash, params, settings):
    s = {k: v for k, v in settings.items() if k not in _NOT_KEYED}
    h = hashlib.sha256()
    h.update(VERSION.encode())
    for v in _law_versions(params):  # nothing for a set without such a law: its keys are unchanged
        h.update(v.encode())
    h.update(spec_hash.encode())
    h.update(_canon(params).encode())
    h.update(_canon(s).encode())
    return h.hexdigest()


# ---------------------------------------------------------------------------------------------- code version
#: the project's packages a run's engine is followed through (imports into anything else are not the project's)
PROJECT_PACKAGES = ("asphalt_dem", "dem2d", "dem3d", "rheology")
#: per virtual test, the engine modules a run calls (:func:`diagnose.dem.protocol._simulate_itt`,
#: :func:`diagnose.dem.dsr._simulate_dsr`, :func:`diagnose.dem.dynmod._simulate_dynmod`): each is followed through
#: every import it makes (at module level or inside a function) within :data:`PROJECT_PACKAGES`, parents
#: (``__init__``) included, so a new module a contact law imports is fingerprinted without a word here
ENGINE_MODULES = {"itt": ("dem2d.itt",),
                  "dsr": ("dem3d.virtual_dsr", "dem3d.mastic"),
                  "dynmod": ("dem3d.dynmod", "rheology.contact", "rheology.isotherms")}
#: per virtual test, the diagnose modules that hold the run itself, hashed whole but not followed (their other
#: imports read files, fit and report: none of it runs inside a job): the Dask task and its refusals
#: (``runner``), the test's simulate function (``protocol`` for the ITT, ``dsr``, ``dynmod``) and, for dynmod, the
#: parameter editing its runs do at each sweep's temperature (``effects``: ``copy_params``, ``scale_macro``)
RUN_MODULES = {"itt": ("diagnose.dem.runner", "diagnose.dem.protocol"),
               "dsr": ("diagnose.dem.runner", "diagnose.dem.dsr"),
               "dynmod": ("diagnose.dem.runner", "diagnose.dem.dynmod", "diagnose.dem.effects")}
#: modules never followed: they draw pictures or write visualisation files, never a number of a run
PICTURE_MODULES = ("asphalt_dem.plotting", "dem2d.plots", "dem3d.plots", "dem3d.vtk", "rheology.plots")
#: the libraries whose version is part of the code version when the engine imports them (they compute the run;
#: matplotlib, tqdm, threadpoolctl … only draw or report, and upgrading them must not discard a cache); numba brings
#: llvmlite, its code generator, and the Python version is recorded too
NUMERIC_LIBRARIES = ("numpy", "numba", "scipy")
#: the escape hatch's environment variable (:func:`code_policy`)
CODE_ENV = "ASPHALT_DEM_CACHE_CODE"

_CODE = {}  # test -> (fingerprint, [(module, sha256 of its source)]): once per process


def _module_file(name):
    """The source file of a project module, found under its top package's folder (nothing is imported)."""
    top, _, rest = name.partition(".")
    spec = importlib.util.find_spec(top)
    if spec is None or not spec.submodule_search_locations:
        return None
    base = Path(list(spec.submodule_search_locations)[0])
    p = base.joinpath(*rest.split(".")) if rest else base
    for f in (p / "__init__.py", p.with_suffix(".py")):
        if f.is_file():
            return f
    return None


def _imports(name, source, is_package):
    """The module names one module's source imports (every ``import``/``from`` statement, anywhere in it)."""
    pkg = name if is_package else name.rpartition(".")[0]
    out = set()
    for n in ast.walk(ast.parse(source)):
        if isinstance(n, ast.Import):
            out.update(a.name for a in n.names)
        elif isinstance(n, ast.ImportFrom):
            if n.level:
                parts = pkg.split(".")
                base = ".".join(parts[:len(parts) - (n.level - 1)] + ([n.module] if n.module else []))
            else:
                base = n.module or ""
            out.add(base)
            out.update(f"{base}.{a.name}" for a in n.names)  # a submodule imported by name (from . import kernels)
    return out


def _lib_version(name):
    """The installed version of the library imported as ``name`` (``unknown`` when it has no distribution)."""
    from importlib import metadata

    for dist in (name, None):
        try:
            if dist is None:  # an import name that is not its distribution's (slower: every distribution read)
                dist = (metadata.packages_distributions().get(name) or [name])[0]
            return f"{dist}=={metadata.version(dist)}"
        except Exception:  # noqa: BLE001 - a name without a distribution (a vendored or frozen module)
            continue
    return "unknown"


def code_modules(test="itt"):
    """[(module, sha256 of its source bytes)] of the code a run of ``test`` goes through, sorted: the closure of
    :data:`ENGINE_MODULES` within :data:`PROJECT_PACKAGES` (less :data:`PICTURE_MODULES`) and :data:`RUN_MODULES`;
    and ``("lib:NAME", "DIST==VERSION")`` of every third-party library that closure imports (numpy, numba …: a
    new numba compiles the kernels anew, and a bonded-disk run is chaotic in its round-off). A module whose
    source cannot be read counts as ``missing``."""
    return _code(test)[1]


def code_version(test="itt"):
    """The fingerprint (24 hex digits) of the source bytes of the code a run of ``test`` goes through
    (:func:`code_modules`); computed once per process. Not docs, not the fitting or the ladder: they choose
    which runs are made, and what a run gives depends only on its job and this code."""
    return _code(test)[0]


def _code(test):
    if test not in _CODE:
        if test not in ENGINE_MODULES:
            raise KeyError(f"no code version for virtual test '{test}' (cache.ENGINE_MODULES)")
        seen, libs = {}, set()
        todo = list(ENGINE_MODULES[test])
        while todo:
            m = todo.pop()
            top = m.split(".")[0]
            if top in NUMERIC_LIBRARIES:
                libs.add(top)  # a numeric library the engine imports: its version is part of the code
            if m in seen or m in PICTURE_MODULES or top not in PROJECT_PACKAGES:
                continue
            f = _module_file(m)
            if f is None:
                if m in ENGINE_MODULES[test]:
                    seen[m] = "missing"
                continue  # a name imported from a module (from .x import f), not a module
            src = f.read_bytes()
            seen[m] = hashlib.sha256(src).hexdigest()
            parts = m.split(".")
            todo.extend(".".join(parts[:k]) for k in range(1, len(parts)))  # the packages it runs on import
            todo.extend(_imports(m, src, f.name == "__init__.py"))
        for m in RUN_MODULES[test]:
            f = _module_file(m)
            seen[m] = hashlib.sha256(f.read_bytes()).hexdigest() if f is not None else "missing"
        if "numba" in libs:
            libs.add("llvmlite")  # numba's code generator: within numba's allowed range it can change on its own
        for lib in libs:
            seen[f"lib:{lib}"] = _lib_version(lib)
        seen["python"] = sys.version.split()[0]
        mods = sorted(seen.items())
        h = hashlib.sha256(f"{VERSION}|{test}".encode())
        for m, d in mods:
            h.update(f"{m}={d};".encode())
        _CODE[test] = (h.hexdigest()[:24], mods)
    return _CODE[test]


_WARNED = []


def code_policy():
    """``check`` (default: an entry is reused only by the code that made it) or ``ignore``
    (``ASPHALT_DEM_CACHE_CODE=ignore``: whatever code made it; said loudly on stderr, once per process)."""
    from asphalt_dem.errors import InputError

    v = os.environ.get(CODE_ENV, "").strip().lower()
    if v in ("", "check"):
        return "check"
    if v != "ignore":
        raise InputError(f"{CODE_ENV}={os.environ[CODE_ENV]!r} is not a cache policy", field=CODE_ENV,
                         fix=f"unset {CODE_ENV} (runs are reused only by the code that made them), or set it to "
                             "ignore (reuse them whatever code made them: only when you KNOW your change alters no "
                             "run's result)")
    if not _WARNED:
        _WARNED.append(True)
        print(f"asphalt-dem: WARNING: {CODE_ENV}=ignore: cached DEM runs are reused WHATEVER CODE MADE THEM; a "
              "change that alters results replays stale runs (recorded in the JSON as code_version.cache_code)",
              file=sys.stderr)
    return "ignore"


class RunCache:
    """``get(key, code)`` → the result stored for the content key by code version ``code``, or None;
    ``put(key, result)`` stores it under the code version that made it (``result["code_version"]``; a result
    without one is not kept). ``any_code=True`` (``ASPHALT_DEM_CACHE_CODE=ignore``): ``get`` takes an entry of
    another code version when there is none of ``code`` (the newest). ``directory=None``: in memory only;
    ``enabled=False``: no cache at all (every get misses, nothing is kept)."""

    def __init__(self, directory=None, enabled=True):
        self.dir = Path(directory) if directory is not None and enabled else None
        self.enabled = bool(enabled)
        self.mem = {}  # key -> {code version: result}

    def _folder(self, key):
        return self.dir / key[:2] / key

    def _read(self, path, code):
        try:
            r = json.loads(path.read_text())
        except (OSError, ValueError):
            return None  # a damaged entry is a miss (atomic writes make this rare)
        # an entry that does not say which code made it, or says other than its name, is no entry
        return r if isinstance(r, dict) and r.get("code_version") == code else None

    def get(self, key, code, any_code=False):
        if not self.enabled:
            return None
        mine = self.mem.get(key, {})
        if code in mine:
            return mine[code]
        if self.dir is not None:
            r = self._read(self._folder(key) / f"{code}.json", code)
            if r is not None:
                self.mem.setdefault(key, {})[code] = r
                return r
        if not any_code:
            return None
        # any code (ASPHALT_DEM_CACHE_CODE=ignore): the newest entry — on disk by its time, in memory (no folder)
        # the last one stored (dicts keep their insertion order)
        if self.dir is None or not self._folder(key).is_dir():
            return next(reversed(mine.values())) if mine else None
        for p in sorted(self._folder(key).glob("*.json"), key=lambda p: p.stat().st_mtime, reverse=True):
            r = self._read(p, p.stem)
            if r is not None:
                self.mem.setdefault(key, {})[p.stem] = r
                return r
        return None

    def put(self, key, result):
        code = result.get("code_version") if isinstance(result, dict) else None
        if not self.enabled or not isinstance(code, str) or not code:
            return
        self.mem.setdefault(key, {})[code] = result
        if self.dir is not None:
            write_json(self._folder(key) / f"{code}.json", result)
