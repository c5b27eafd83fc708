"""The measurement CSV of the contract (long format, one row per observation).

Columns (header names exact):

* ``test`` (``dsr`` | ``dynmod`` | ``itt`` | ``mscr``), ``specimen`` (replicate id);
* frequency sweeps: ``temperature_C``, ``frequency_Hz`` and ``G_star_Pa`` + ``phase_deg`` (dsr) or
  ``E_star_MPa`` + ``phase_deg`` (dynmod);
* MSCR: ``temperature_C``, ``stress_kPa``, ``recovery_pct``, ``Jnr_1_kPa``;
* ITT curves: ``specimen``, ``displacement_mm``, ``load_kN`` (``test`` may be absent), per-specimen test
  columns ``diameter_mm``, ``thickness_mm``, ``rate_mm_min`` when known, and a text label ``point`` (e.g.
  ``origin``, ``peak``, ``post85`` of the IDEAL-CT's sparse points) that is kept but never a condition;
* any other column is a numeric *condition* (``strain_pct``, ``rap_pct``, ``filler_ratio`` …; for ITT
  curves ``temperature_C`` too).

:func:`load` reads one or several files (a dataset may hold several tests of one material) and
returns a :class:`Measurements` with the sweeps, MSCR results and ITT curves as arrays, moduli in
SI (Pa) inside. Every problem is an :class:`~asphalt_dem.errors.InputError` naming file, row
(1-based, header = row 1) and column.

ITT curves are read here once for every user (``asphalt-dem itt --measured`` and the DEM's
calibrate / diagnose, :func:`diagnose.dem.protocol.read_itt_curves`): points stay in file order (loading
order) and a curve whose displacement goes backwards, a negative load or displacement, a condition that
changes along one curve and a specimen id in two files are refused.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import InputError

SWEEP_TESTS = ("dsr", "dynmod")
KNOWN_TESTS = ("dsr", "dynmod", "itt", "mscr")
#: text columns (kept as text, never numbers or conditions): ``point`` labels an ITT curve's points
TEXT_COLUMNS = ("test", "specimen", "point")
#: per-specimen ITT test columns: they set the test of a specimen, they are not conditions
ITT_TEST_COLUMNS = ("diameter_mm", "thickness_mm", "rate_mm_min")
#: the lab plate speed when neither the file (``rate_mm_min``) nor the command (``--rate-mm-min``) gives one:
#: the IDEAL-CT's 50 mm/min (ASTM D8225), the test the measured ITT curves of this project come from
DEFAULT_RATE_MM_MIN = 50.0
_REQUIRED = {
    "dsr": ("specimen", "temperature_C", "frequency_Hz", "G_star_Pa", "phase_deg"),
    "dynmod": ("specimen", "temperature_C", "frequency_Hz", "E_star_MPa", "phase_deg"),
    "mscr": ("specimen", "temperature_C", "stress_kPa", "recovery_pct", "Jnr_1_kPa"),
    "itt": ("specimen", "displacement_mm", "load_kN"),
}
_MEASURED = {
    "dsr": ("G_star_Pa", "phase_deg"),
    "dynmod": ("E_star_MPa", "phase_deg"),
    "mscr": ("recovery_pct", "Jnr_1_kPa"),
    "itt": ("load_kN",),
}
#: columns that are part of a test's schema (never conditions)
SCHEMA_COLUMNS = {"test", "specimen", "temperature_C", "frequency_Hz", "G_star_Pa", "E_star_MPa",
                  "phase_deg", "stress_kPa", "recovery_pct", "Jnr_1_kPa", "displacement_mm", "load_kN", "point"}
#: ITT columns that are never conditions (temperature_C is one for an ITT: ageing, temperature series)
ITT_SCHEMA_COLUMNS = ("test", "specimen", "point", "displacement_mm", "load_kN", *ITT_TEST_COLUMNS)


@dataclass
class Sweep:
    """Frequency-sweep points (all dsr, or all dynmod) as arrays of equal length n.

    ``modulus_Pa`` is |G*| (dsr) or |E*| (dynmod, converted from MPa) in Pa; ``conditions`` maps
    each condition column to a float array (NaN where a row left it empty); ``source`` gives
    ``file:row`` of every point, for messages.
    """

    test: str
    specimen: np.ndarray
    temperature_C: np.ndarray
    frequency_Hz: np.ndarray
    modulus_Pa: np.ndarray
    phase_deg: np.ndarray
    conditions: dict = field(default_factory=dict)
    source: list = field(default_factory=list)

    @property
    def n(self):
        return len(self.frequency_Hz)

    @property
    def modulus_name(self):
        return "G_star_Pa" if self.test == "dsr" else "E_star_MPa"

    @property
    def omega(self):
        """Angular frequency, rad/s."""
        return 2.0 * np.pi * self.frequency_Hz

    @property
    def complex_modulus(self):
        """Measured complex modulus, Pa."""
        d = np.deg2rad(self.phase_deg)
        return self.modulus_Pa * (np.cos(d) + 1j * np.sin(d))

    def subset(self, mask):
        """A new Sweep with the points where ``mask`` is true."""
        mask = np.asarray(mask)
        idx = np.flatnonzero(mask) if mask.dtype == bool else mask
        return Sweep(self.test, self.specimen[idx], self.temperature_C[idx], self.frequency_Hz[idx],
                     self.modulus_Pa[idx], self.phase_deg[idx],
                     {k: v[idx] for k, v in self.conditions.items()},
                     [self.source[i] for i in idx] if self.source else [])

    def varying_conditions(self):
        """Condition columns whose finite values take more than one value."""
        out = []
        for k, v in self.conditions.items():
            f = v[np.isfinite(v)]
            if f.size and np.ptp(f) > 0:
                out.append(k)
        return out


@dataclass
class Mscr:
    """MSCR results (ASTM D7405): one row per specimen and stress level."""

    specimen: np.ndarray
    temperature_C: np.ndarray
    stress_kPa: np.ndarray
    recovery_pct: np.ndarray
    Jnr_1_kPa: np.ndarray
    conditions: dict = field(default_factory=dict)
    source: list = field(default_factory=list)

    @property
    def n(self):
        return len(self.stress_kPa)


@dataclass
class IttCurve:
    """One measured ITT load–displacement curve, its points in file (loading) order.

    ``conditions``: one value per condition column (NaN where the curve leaves it empty); ``test``: the
    per-specimen test columns given (``diameter_mm``, ``thickness_mm``, ``rate_mm_min``); ``source``: its file;
    ``rows``: the file row of each point; ``points``: the ``point`` labels (empty strings without that column).
    """

    specimen: str
    displacement_mm: np.ndarray
    load_kN: np.ndarray
    conditions: dict = field(default_factory=dict)
    test: dict = field(default_factory=dict)
    source: str = ""
    rows: list = field(default_factory=list)
    points: list = field(default_factory=list)


@dataclass
class Measurements:
    """Everything read from one or several measurement files."""

    sweeps: dict = field(default_factory=dict)  # test name ('dsr' | 'dynmod') -> Sweep
    mscr: Mscr | None = None
    itt: list = field(default_factory=list)  # IttCurve
    files: list = field(default_factory=list)

    @property
    def sweep(self):
        """The one frequency sweep of the dataset (error if there are both dsr and dynmod)."""
        if not self.sweeps:
            raise InputError("no frequency-sweep rows (test = dsr or dynmod)",
                             path=", ".join(map(str, self.files)),
                             fix="give a file with test,specimen,temperature_C,frequency_Hz,G_star_Pa,phase_deg rows")
        if len(self.sweeps) > 1:
            raise InputError("both dsr and dynmod rows: fit one kind of modulus at a time",
                             path=", ".join(map(str, self.files)), fix="split the file by test")
        return next(iter(self.sweeps.values()))


def _num(text, path, row, col):
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"'{text}' is not a number", path=path, field=f"row {row}, column {col}",
                         fix="write a plain decimal number (e.g. 1.5e6) or leave a condition cell empty") from None
    if math.isnan(v) or math.isinf(v):
        raise InputError(f"'{text}' is not a finite number", path=path, field=f"row {row}, column {col}",
                         fix="remove the row or give a measured value")
    return v


def _check_row(test, rec, path, row):
    if test in ("dsr", "dynmod"):
        mcol = _MEASURED[test][0]
        if rec[mcol] <= 0:
            raise InputError(f"modulus {rec[mcol]:g} is not positive", path=path, field=f"row {row}, column {mcol}",
                             fix="moduli are magnitudes > 0; check units and sign")
        if not 0.0 <= rec["phase_deg"] <= 90.0:
            raise InputError(f"phase angle {rec['phase_deg']:g}° is outside 0–90°", path=path,
                             field=f"row {row}, column phase_deg",
                             fix="give the phase angle in degrees between 0 (elastic) and 90 (viscous)")
        if rec["frequency_Hz"] <= 0:
            raise InputError(f"frequency {rec['frequency_Hz']:g} Hz is not positive", path=path,
                             field=f"row {row}, column frequency_Hz", fix="give frequencies in Hz > 0")
    if test == "mscr" and rec["stress_kPa"] <= 0:
        raise InputError(f"stress level {rec['stress_kPa']:g} kPa is not positive", path=path,
                         field=f"row {row}, column stress_kPa",
                         fix="give the creep stress in kPa (0.1 and 3.2 for ASTM D7405)")


def read_rows(path):
    """Read one CSV into a list of (row number, test, dict of values) with numbers parsed."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            try:
                header = [h.strip() for h in next(reader)]
            except StopIteration:
                raise InputError("the file is empty", path=path, fix="give a CSV with a header row") from None
            rows = list(reader)
    except FileNotFoundError:
        raise InputError("no such file", path=path, fix="check the path") from None
    except UnicodeDecodeError:
        raise InputError("not a text CSV file", path=path, fix="give a comma-separated text file") from None
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        where = [k + 1 for k, h in enumerate(header) if h == dup[0]]
        raise InputError(f"duplicate column(s) {dup} (header cells {', '.join(map(str, where))})", path=path,
                         field=f"row 1, column {dup[0]}", fix="name each column once")
    has_test = "test" in header
    if not has_test and not {"displacement_mm", "load_kN"} <= set(header):
        raise InputError("missing column 'test'", path=path, field="header",
                         fix="add a column test with dsr, dynmod, mscr or itt on every row")
    out = []
    for i, cells in enumerate(rows, start=2):
        if not any(c.strip() for c in cells):
            continue
        if len(cells) != len(header):
            # name the first column that has no cell (a short row) or the first cell without a column
            col = (f"column {header[len(cells)]}" if len(cells) < len(header)
                   else f"column {len(header) + 1} (beyond the last header column {header[-1]})")
            raise InputError(f"{len(cells)} cells but the header has {len(header)}", path=path,
                             field=f"row {i}, {col}", fix="give one value per column (empty for a missing condition)")
        raw = dict(zip(header, (c.strip() for c in cells)))
        test = raw.get("test", "itt").lower() if has_test else "itt"
        if test not in KNOWN_TESTS:
            raise InputError(f"unknown test '{test}'", path=path, field=f"row {i}, column test",
                             fix=f"use one of {', '.join(KNOWN_TESTS)}")
        for col in _REQUIRED[test]:
            if col not in header:
                raise InputError(f"missing column '{col}' needed by test '{test}'", path=path, field="header",
                                 fix=f"a {test} file needs columns {', '.join(_REQUIRED[test])}")
        if test == "itt" and not raw.get("specimen"):
            raise InputError("empty specimen id", path=path, field=f"row {i}, column specimen",
                             fix="give every row the id of its specimen (the name of its DEM specimen .npz)")
        rec = {"specimen": raw.get("specimen") or "1"}
        for col, text in raw.items():
            if col in TEXT_COLUMNS:
                if col == "point":
                    rec[col] = text
                continue
            if text == "":
                if col in _REQUIRED[test]:
                    raise InputError("empty cell in a required column", path=path, field=f"row {i}, column {col}",
                                     fix="fill in the value or remove the row")
                rec[col] = math.nan
                continue
            rec[col] = _num(text, path, i, col)
        _check_row(test, rec, path, i)
        out.append((i, test, rec))
    if not out:
        raise InputError("the file has a header but no data rows", path=path,
                         field=f"row 2, columns {', '.join(header)}", fix="add measurements")
    return header, out


def load(paths):
    """Read one or several measurement CSV files into :class:`Measurements`."""
    if isinstance(paths, (str, Path)):
        paths = [paths]
    paths = [Path(p) for p in paths]
    by_test: dict[str, list] = {}
    cond_names: dict[str, list] = {}
    for p in paths:
        header, rows = read_rows(p)
        for i, test, rec in rows:
            by_test.setdefault(test, []).append((p, i, rec))
        for test in {t for _, t, _ in rows}:
            skip = ITT_SCHEMA_COLUMNS if test == "itt" else SCHEMA_COLUMNS
            for c in header:
                if c not in skip and c not in cond_names.setdefault(test, []):
                    cond_names[test].append(c)
    m = Measurements(files=paths)
    for test, items in by_test.items():
        if test == "itt":
            m.itt = itt_curves(items, cond_names.get("itt", []))
            continue
        src = [f"{p}:{i}" for p, i, _ in items]
        recs = [r for _, _, r in items]
        conds = {c: np.array([r.get(c, math.nan) for r in recs], float) for c in cond_names.get(test, [])}
        col = lambda name: np.array([r[name] for r in recs], float)  # noqa: E731
        spec = np.array([r["specimen"] for r in recs], dtype=object)
        if test in SWEEP_TESTS:
            mod = col("G_star_Pa") if test == "dsr" else col("E_star_MPa") * 1e6
            m.sweeps[test] = Sweep(test, spec, col("temperature_C"), col("frequency_Hz"), mod, col("phase_deg"),
                                   conds, src)
        else:
            m.mscr = Mscr(spec, col("temperature_C"), col("stress_kPa"), col("recovery_pct"), col("Jnr_1_kPa"),
                          conds, src)
    return m


def itt_curves(items, cond_names):
    """[IttCurve] from ``items`` = [(file, row, record)] of ``itt`` rows (see :func:`read_rows`), one curve per
    specimen id, its points in file order. Refused (one :class:`InputError` naming file, specimen, row and
    column, and the fix): a specimen id in two files, a displacement that goes backwards, a negative load or
    displacement, fewer than two points or no positive peak, a condition that changes along one curve, a test
    column (diameter, thickness, rate) that is not positive."""
    by_spec = {}
    for path, row, rec in items:
        sid = rec["specimen"]
        item = by_spec.setdefault(sid, {"source": str(path), "pts": []})
        if item["source"] != str(path):
            raise InputError(f"specimen '{sid}' appears in two files ({item['source']} and {path})", path=path,
                             field=f"row {row}, column specimen", fix="give each measured specimen a unique id")
        item["pts"].append((row, rec))
    out = []
    for sid, item in by_spec.items():
        pts, src = item["pts"], item["source"]
        d = np.array([r["displacement_mm"] for _, r in pts], float)
        f = np.array([r["load_kN"] for _, r in pts], float)
        rws = [row for row, _ in pts]
        back = np.flatnonzero(np.diff(d) < 0)
        if back.size:
            k = int(back[0]) + 1
            raise InputError(f"specimen {sid}: displacement goes backwards ({d[k - 1]:g} then {d[k]:g} mm)",
                             path=src, field=f"row {rws[k]}, column displacement_mm",
                             fix="give each curve's points in loading order with non-decreasing displacement "
                                 "(plate travel from the first contact, mm)")
        if np.any(f < 0):
            k = int(np.flatnonzero(f < 0)[0])
            raise InputError(f"specimen {sid}: negative load {f[k]:g} kN", path=src,
                             field=f"row {rws[k]}, column load_kN", fix="loads are compressive magnitudes in kN")
        if np.any(d < 0):
            k = int(np.flatnonzero(d < 0)[0])
            raise InputError(f"specimen {sid}: negative displacement {d[k]:g} mm", path=src,
                             field=f"row {rws[k]}, column displacement_mm", fix="measure plate travel from 0")
        if len(d) < 2 or f.max() <= 0:
            raise InputError(f"specimen {sid}: a curve needs at least two points and a positive peak",
                             path=src, field=f"row {rws[0]}, column load_kN",
                             fix="give the origin, the peak and post-peak points at least")
        cond = {}
        for c in cond_names:
            vals = {r.get(c, math.nan) for _, r in pts}
            vals = {v for v in vals if np.isfinite(v)}
            if len(vals) > 1:
                raise InputError(f"specimen {sid}: condition {c} changes along the curve ({sorted(vals)})",
                                 path=src, field=f"row {rws[0]}, column {c}", fix="a condition is one value per specimen")
            cond[c] = vals.pop() if vals else math.nan
        geo = {}
        for c in ITT_TEST_COLUMNS:
            vals = [(row, r[c]) for row, r in pts if c in r and np.isfinite(r[c])]
            if not vals:
                continue
            if len({v for _, v in vals}) > 1:
                raise InputError(f"specimen {sid}: {c} changes along the curve", path=src,
                                 field=f"row {vals[0][0]}, column {c}", fix=f"give one {c} per specimen")
            row, v = vals[0]
            if v <= 0:
                raise InputError(f"specimen {sid}: {c} = {v:g} must be positive", path=src,
                                 field=f"row {row}, column {c}", fix=f"give {c} of the lab specimen/test")
            geo[c] = float(v)
        out.append(IttCurve(str(sid), d, f, cond, geo, src, rws, [r.get("point", "") for _, r in pts]))
    return out


def write_sweep_csv(path, sweep: Sweep):
    """Write a Sweep back in the contract's schema (atomically)."""
    from .fileio import atomic_path

    mcol = sweep.modulus_name
    scale = 1.0 if sweep.test == "dsr" else 1e-6
    cols = ["test", "specimen", "temperature_C", "frequency_Hz", *sweep.conditions, mcol, "phase_deg"]
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for k in range(sweep.n):
            w.writerow([sweep.test, sweep.specimen[k], f"{sweep.temperature_C[k]:.6g}",
                        f"{sweep.frequency_Hz[k]:.8g}",
                        *(("" if not np.isfinite(v[k]) else f"{v[k]:.8g}") for v in sweep.conditions.values()),
                        f"{sweep.modulus_Pa[k] * scale:.8g}", f"{sweep.phase_deg[k]:.6g}"])
