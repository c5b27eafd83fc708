"""What the dem3d subcommands (``cli_dsr``, ``cli_dynmod``) share and only they need: the frequency-list
option. Reading a ``--params`` file is :func:`dem3d.presets.read_params` and reading ``--measured`` rows
:func:`dem3d.measured.measured_sweep` (library functions, re-exported here for the commands)."""
from __future__ import annotations

from asphalt_dem.errors import InputError

from .measured import measured_sweep  # noqa: F401
from .presets import read_params  # noqa: F401


def parse_frequencies(text, field="--frequencies-hz"):
    """A comma-separated list of numbers (Hz, or °C for ``--temperatures-c``) as floats."""
    try:
        f = [float(x) for x in str(text).split(",") if x.strip()]
    except ValueError:
        raise InputError(f"cannot read frequencies {text!r}", field=field,
                         fix="give comma-separated numbers in Hz, e.g. 0.01,0.1,1,10") from None
    return f
