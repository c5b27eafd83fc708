"""A registry of classes by ``name`` whose modules are imported on first use (one per package: rheology's
base models and effects).

``register, load, known, get = lazy_registry(__name__, MODULES, TABLE)`` in a package's ``__init__``:
``@register`` on a class puts it in ``TABLE`` under its ``name``; ``load()`` imports the package's
``MODULES`` once (each registers itself) and returns ``TABLE``; ``known()`` the sorted names;
``get(name)`` the class or None. ``TABLE`` stays a plain dict that tests may extend.
"""
from __future__ import annotations

import importlib


def lazy_registry(package, modules, table):
    def register(cls):
        table[cls.name] = cls
        return cls

    def load():
        if len(table) < len(modules):
            for m in modules:
                importlib.import_module(f"{package}.{m}")
        return table

    def known():
        return sorted(load())

    def get(name):
        return load().get(name)

    return register, load, known, get
