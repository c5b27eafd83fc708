"""``asphalt-dem params NAME [--json OUT]``: print a named parameter set, resolved, as a valid --params file.

NAME is a dem2d preset (``dem2d.params.PRESETS``: the ``itt`` parameter sets) or a dem3d preset
(``dem3d.presets.PRESETS``: P.json of ``dsr`` / ``dynmod``); ``dem2d:NAME`` / ``dem3d:NAME`` pick the
package when a name is in both. The printed JSON is what the command runs with: ``itt --params`` and
``dsr``/``dynmod --params`` accept it unchanged, so a user can start from it and edit.
"""
from __future__ import annotations

import json
import sys


def _registries():
    from dem2d import params as p2
    from dem3d import presets as p3

    return {"dem2d": (p2.PRESETS, lambda n: p2.load_params(preset=n), "itt --params"),
            "dem3d": (p3.PRESETS, p3.resolve, "dsr/dynmod --params")}


def known():
    """Every known name, by package: {"dem2d": [...], "dem3d": [...]}."""
    return {pkg: sorted(reg) for pkg, (reg, _, _) in _registries().items()}


def resolve(name):
    """(package, resolved dict) of a preset name; an unknown or ambiguous name lists the known ones."""
    from .errors import InputError

    regs = _registries()
    pkg, _, bare = name.partition(":") if ":" in name else ("", "", name)
    if pkg and pkg not in regs:
        raise InputError(f"unknown package prefix '{pkg}:'", field="NAME", fix="use dem2d:NAME or dem3d:NAME")
    hits = [p for p, (reg, _, _) in regs.items() if (not pkg or p == pkg) and bare in reg]
    listing = "; ".join(f"{p}: {', '.join(v) if v else '(none)'}" for p, v in known().items())
    if not hits:
        raise InputError(f"unknown parameter set '{name}'", field="NAME", fix=f"choose one of {listing}")
    if len(hits) > 1:
        raise InputError(f"'{name}' is a preset of both {' and '.join(hits)}", field="NAME",
                         fix=f"write {hits[0]}:{bare} or {hits[1]}:{bare}")
    return hits[0], regs[hits[0]][1](bare)


def add_arguments(p):
    p.add_argument("name", metavar="NAME", nargs="?", default=None,
                   help="preset name (dem2d: itt; dem3d: dsr/dynmod); leave out to list them")
    p.add_argument("--json", default=None, metavar="OUT",
                   help="also write the parameter set to OUT (a valid --params file)")


def run(args):
    from .fileio import write_json

    if args.name is None:
        for pkg, names in known().items():
            cmd = _registries()[pkg][2]
            print(f"{pkg} ({cmd}): {', '.join(names) if names else '(none)'}")
        return 0
    pkg, d = resolve(args.name)
    text = json.dumps(d, indent=2, allow_nan=False)
    if args.json:
        write_json(args.json, d)
        print(f"wrote {args.json} ({pkg} preset '{d.get('name', args.name)}')", file=sys.stderr)
    print(text)
    return 0
