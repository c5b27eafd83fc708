"""The ``asphalt-dem`` command: one subcommand per module, imported only when chosen.

:data:`COMMANDS` is the one place that lists them: subcommand NAME is the module ``PKG/cli_NAME.py`` of the
package whose library it calls, with its one-line help here. Each module defines ``add_arguments(parser)``
and ``run(args) -> int`` and stays thin: check options, load, call the library, write
(docs/dev/where-things-go.md, "A new subcommand"). :func:`main` takes an argument list so tests call it
in-process. Bad input (an
:class:`~asphalt_dem.errors.InputError`) prints one line and exits 2; an unexpected error prints one
line and exits 1 unless ``--debug`` asks for the traceback.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from . import __version__
from .errors import InputError, SimulationError

#: subcommand name -> (module, one-line help); modules are imported lazily
COMMANDS = {
    "synth": ("imaging.cli_synth", "synthetic asphalt cross-section image with its exact label image"),
    "specimen": ("imaging.cli_specimen", "cross-section image -> disk specimen (.npz) for the 2D DEM"),
    "itt": ("dem2d.cli_itt", "indirect tensile test of a disk specimen in the bonded 2D DEM"),
    "fit": ("rheology.cli_fit", "fit a linear-viscoelastic model to DSR / dynamic-modulus data"),
    "mscr": ("rheology.cli_mscr", "predict MSCR (ASTM D7405) from a fitted model; compare with measurements"),
    "diagnose": ("diagnose.cli_diagnose", "find which physical effect a model is missing, add it, show the error fall"),
    "calibrate": ("diagnose.dem.cli_calibrate", "fit DEM factors (stiffness, strength, effects) to measured ITT curves"),
    "dsr": ("dem3d.cli_dsr", "virtual DSR frequency sweep on a 3D DEM mastic specimen"),
    "dynmod": ("dem3d.cli_dynmod", "virtual tension-compression dynamic-modulus test on a 3D mixture prism"),
    "params": ("asphalt_dem.cli_params", "print a named parameter set (dem2d or dem3d preset) as a valid --params JSON"),
}


def _parser(chosen=None):
    p = argparse.ArgumentParser(prog="asphalt-dem", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"asphalt-dem {__version__}")
    p.add_argument("--debug", action="store_true", help="show the full traceback on errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    mods = {}
    for name, (modname, helptext) in COMMANDS.items():
        sp = sub.add_parser(name, help=helptext, description=helptext)
        if name == chosen:
            mod = importlib.import_module(modname)
            mod.add_arguments(sp)
            mods[name] = mod
    return p, mods


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    chosen = next((a for a in argv if a in COMMANDS), None)
    try:
        parser, mods = _parser(chosen)
    except ImportError as e:  # a subcommand whose module is missing
        print(f"asphalt-dem: {chosen}: not available ({e})", file=sys.stderr)
        return 1
    args = parser.parse_args(argv)
    if not args.command:
        parser.print_help()
        return 0
    try:
        return int(mods[args.command].run(args) or 0)
    except InputError as e:
        print(f"asphalt-dem {args.command}: error: {e}", file=sys.stderr)
        return 2
    except SimulationError as e:
        print(f"asphalt-dem {args.command}: simulation stopped: {e}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print(f"asphalt-dem {args.command}: interrupted; files already written are complete", file=sys.stderr)
        return 130
    except Exception as e:  # noqa: BLE001 - the CLI's last line of defence
        if args.debug:
            raise
        print(f"asphalt-dem {args.command}: unexpected error: {type(e).__name__}: {e} "
              f"(run with --debug for the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
