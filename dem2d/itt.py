"""The indirect tensile test (ITT, Brazilian test) on a disk specimen.

Plates close at a constant simulated speed until the load falls below ``stop_fraction`` of its peak
after the peak (or the travel reaches ``max_travel_fraction`` of the diameter). The lab rate (mm/min) is
mapped to the simulation by an explicit time scale s: the plates move s times faster and every
viscosity is divided by s, so each Deborah number (relaxation time / loading time) is the lab's.
Masses may be scaled too (``mass_scale``); every factor is reported in ``summary.json``.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import time
from pathlib import Path

import numpy as np

from asphalt_dem.errors import InputError, SimulationError
from asphalt_dem.fileio import atomic_path, write_json

from . import kernels as K
from . import params as prm
from .engine import System
from .plates import ConstantRate


def its_MPa(peak_N, diameter_m, thickness_m):
    """ITS = 2P/(π D t), MPa."""
    return 2.0 * peak_N / (math.pi * diameter_m * thickness_m) / 1e6


def post_peak_displacements(d_mm, f_kN, levels=(0.85, 0.75, 0.65)):
    """Plate travel (mm) from the peak until the load first falls below each fraction of the peak (linear
    interpolation between curve points; None where the curve never falls that far)."""
    d, f = np.asarray(d_mm, float), np.asarray(f_kN, float)
    i = int(np.argmax(f))
    out = []
    for lv in levels:
        below = np.flatnonzero(f[i:] < lv * f[i])
        if below.size == 0:
            out.append(None)
            continue
        k = i + int(below[0])
        x = d[k - 1] + (lv * f[i] - f[k - 1]) * (d[k] - d[k - 1]) / (f[k] - f[k - 1])
        out.append(float(x - d[i]))
    return out


def flatten_caps(spec, strip_fraction):
    """Remove the disks above/below the chords of width ``strip_fraction`` × D at the top and bottom.

    Flat plates on a round disc of disks first touch one or two disks, which crush under a point load the
    lab never applies (ITT loading strips are 12.7 mm wide on a 100 mm specimen, AASHTO T 283 / EN 12697-23).
    Flattening the caps gives the plates a contact of the strip's width; the result is still a specimen.
    """
    if strip_fraction <= 0:
        return spec
    import copy

    R = 0.5 * float(spec.diameter_mm)
    r = np.asarray(spec.r_mm, float)
    a = 0.5 * strip_fraction * float(spec.diameter_mm)
    yc = np.sqrt(np.maximum((R - r) ** 2 - a ** 2, 0.0))
    keep = np.abs(np.asarray(spec.y_mm, float)) <= yc + 1e-9
    out = copy.copy(spec)
    for k in ("x_mm", "y_mm", "r_mm", "phase", "grain"):
        setattr(out, k, np.asarray(getattr(spec, k))[keep])
    return out


class IttRun:
    """An ITT in progress: the system, its curve, snapshots and checkpoints."""

    def __init__(self, spec, params, *, rate_mm_min=1.0, steps_to_reference=None, reference_travel_fraction=0.01,
                 stop_fraction=0.7, max_travel_fraction=0.08, chunk=100, mass_scale=1.0, time_scale=None,
                 dt=None, threads=None, damping=None, check_dt=True, source="specimen", max_steps=None,
                 require_phases=True, strip_fraction=0.1):
        if not (rate_mm_min > 0 and math.isfinite(rate_mm_min)):
            raise InputError(f"loading rate {rate_mm_min} mm/min must be positive", field="--rate-mm-min",
                             fix="give the lab's plate speed, e.g. 1 (Sheng et al.) or 50.8 (AASHTO T 283)")
        self.strip_fraction = float(strip_fraction)
        spec = flatten_caps(spec, self.strip_fraction)
        if threads is None:
            threads = 1 if len(spec.x_mm) < 20000 else None  # 2 threads pay only on big, quiet runs
        self.sys = System(spec, params, mass_scale=mass_scale, dt=dt, threads=threads, damping=damping,
                          check_dt=check_dt, source=source,
                          require_phases=require_phases)
        s = self.sys
        D = s.diameter
        self.rate_lab = rate_mm_min * 1e-3 / 60.0
        self.ref_travel = reference_travel_fraction * D
        n_across = D / (2.0 * float(np.median(s.rad)))
        if steps_to_reference is None:
            # measured: the peak load is within 3 % of its slow-loading limit from about 500 steps per disk
            # across the diameter for 1 % plate travel (docs/dem2d.md, "quasi-static honesty")
            steps_to_reference = int(max(20000, 500 * n_across))
        self.steps_to_reference = int(steps_to_reference)
        if time_scale is None:
            v_sim = self.ref_travel / (steps_to_reference * s.dt)
            time_scale = v_sim / self.rate_lab
        self.time_scale = float(time_scale)
        s.set_time_scale(self.time_scale)
        self.v_sim = self.rate_lab * self.time_scale
        self.ctrl = ConstantRate(self.v_sim)
        # start in the steady motion: vertical velocity linear between the plates (no start-up impulse,
        # which would set the whole disc bouncing between the plates at its lowest mode)
        top, bot = s.W[K.W_YTOP], s.W[K.W_YBOT]
        s.vel[:, 1] = -self.v_sim * (s.pos[:, 1] - 0.5 * (top + bot)) / (top - bot)
        self.stop_fraction = stop_fraction
        self.max_travel = max_travel_fraction * D
        self.chunk = int(chunk)
        self.disp, self.force = [0.0], [0.0]
        self.peak_i = 0
        self.snaps = []
        self.done = False
        self.stop_reason = ""
        self.wall_s = 0.0
        self.max_steps = max_steps

    # ---- state
    def scaling(self):
        s = self.sys
        return {"time_scale": self.time_scale, "viscosity_factor": 1.0 / self.time_scale,
                "mass_scale": s.mass_scale, "rate_lab_mm_min": self.rate_lab * 6e4,
                "rate_simulated_mm_s": self.v_sim * 1e3, "dt_s": s.dt, "dt_critical_s": s.dt_crit,
                "dt_safety": s.dt / s.dt_crit, "local_damping": s.damping,
                "steps_per_1pct_diameter_travel": self.steps_to_reference,
                "loading_strip_fraction_of_diameter": self.strip_fraction,
                "rap_stiffness_factor": s.rap_stiffness_factor, "rap_pct": s.rap_pct,
                "rap_friction": prm.rap_friction(s.params, s.rap_pct),
                "simulated_time_s": s.time, "lab_time_equivalent_s": s.time * self.time_scale,
                "note": "plates move time_scale× faster than in the lab; every viscosity is divided by "
                        "time_scale, so relaxation time / loading time (Deborah number) is the lab's"}

    def snapshot(self):
        s = self.sys
        return {"disp_mm": self.disp[-1] * 1e3, "load_kN": self.force[-1] * 1e-3, "pos": s.pos.copy(),
                "vel": s.vel.copy(), "ci": s.ci.copy(), "cj": s.cj.copy(), "fn": s.fn.copy(),
                "cflag": s.cflag.copy()}

    def advance(self, n_chunks=1):
        s = self.sys
        for _ in range(n_chunks):
            if self.done:
                return
            self.ctrl.update(s)
            d0 = s.plate_travel()
            s.mean_load()  # reset the averaging
            try:
                s.step(self.chunk)
            except SimulationError as e:
                raise SimulationError(self._why_blow_up(str(e))) from None
            # the curve point: load averaged over the chunk, at the chunk's mean plate travel
            self.disp.append(0.5 * (d0 + s.plate_travel()))
            self.force.append(s.mean_load())
            f = self.force[-1]
            if f > self.force[self.peak_i]:
                self.peak_i = len(self.force) - 1
            last = self.snaps[-1]["load_kN"] * 1e3 if self.snaps else 0.0
            if f > 0 and f > 1.25 * last and self.peak_i == len(self.force) - 1:
                self.snaps.append(self.snapshot())
                if len(self.snaps) > 40:
                    del self.snaps[1:3]
            pk = self.force[self.peak_i]
            dpk = self.disp[self.peak_i]
            if pk > 0 and f < self.stop_fraction * pk and self._sustained(dpk):
                self.done, self.stop_reason = True, f"load fell below {self.stop_fraction:.0%} of the peak"
            elif self.max_steps is not None and s.steps >= self.max_steps:
                self.done, self.stop_reason = True, f"reached max_steps = {self.max_steps}"
            elif self.disp[-1] >= self.max_travel:
                self.done, self.stop_reason = True, f"plate travel reached {self.max_travel * 1e3:.3g} mm"

    def _why_blow_up(self, msg):
        """The engine's blow-up message, with the cause a user can act on when the disc flows instead of
        cracking: an overlap blow-up while the load is still near its peak (the mortar's Burgers contacts relax
        at this loading rate, and nothing stops the plates pressing disks into each other)."""
        if "contact overlap" not in msg:
            return msg
        pk = self.force[self.peak_i]
        f = self.force[-1]
        if pk <= 0 or f < 0.9 * pk:
            return msg
        travel_pct = 100.0 * self.disp[-1] / self.sys.diameter
        return (f"{msg}. The disc flows instead of cracking: the load is still {100 * f / pk:.0f} % of its peak at "
                f"{self.disp[-1] * 1e3:.3g} mm of plate travel ({travel_pct:.1f} % of the diameter) at "
                f"{self.rate_lab * 6e4:g} mm/min, so the mortar's Burgers contacts relax faster than the bonds load. "
                "Fix: load faster (--rate-mm-min, e.g. the IDEAL-CT's 50) or give the mortar-bearing classes a "
                "compressive hard core (\"core_overlap_fraction\": 0.2 in each class, docs/dem2d.md)")

    def _sustained(self, dpk):
        """The load has stayed below the stop fraction over a travel of 10 % of the travel at the peak (not a
        momentary drop: a bond cluster breaking under a plate unloads for a moment)."""
        lim = self.stop_fraction * self.force[self.peak_i]
        need = 0.1 * max(dpk, 1e-12)
        k = len(self.force) - 1
        while k > self.peak_i and self.force[k] < lim:
            k -= 1
        return self.disp[-1] - self.disp[k + 1 if k + 1 < len(self.disp) else k] >= need

    def initial_snapshot(self):
        pk = self.force[self.peak_i]
        cand = [sn for sn in self.snaps if sn["load_kN"] * 1e3 <= 0.5 * pk]
        return cand[-1] if cand else (self.snaps[0] if self.snaps else self.snapshot())

    # ---- results
    def summary(self):
        s = self.sys
        i = self.peak_i
        br = s.breaks()
        modes = {"tensile": int(np.count_nonzero(br["mode"] == 1)), "shear": int(np.count_nonzero(br["mode"] == 2))}
        by_class = {}
        for c in np.unique(br["class"]):
            m = br["class"] == c
            by_class[prm.CLASSES[c]] = {"tensile": int(np.count_nonzero(br["mode"][m] == 1)),
                                        "shear": int(np.count_nonzero(br["mode"][m] == 2))}
        modes["total"] = modes["tensile"] + modes["shear"]
        modes["by_class"] = by_class
        modes["bonds_initial"] = s.n_bonds0
        en = s.energies()
        en["closure_pct"] = 100.0 * abs(en["residual_J"]) / max(abs(en["plate_work_J"]), 1e-300)
        return {
            "peak_load_kN": self.force[i] * 1e-3,
            "its_MPa": its_MPa(self.force[i], s.diameter, s.thickness),
            "displacement_at_peak_mm": self.disp[i] * 1e3,
            "n_disks": s.N,
            "n_contacts": s.n_contacts(),
            "n_bonds_initial": s.n_bonds0,
            "broken_bonds": modes,
            "scaling": self.scaling(),
            "wall_s": self.wall_s,
            "steps": s.steps,
            "energy": en,
            "stop_reason": self.stop_reason,
            "diameter_mm": s.diameter * 1e3,
            "thickness_mm": s.thickness * 1e3,
            "contact_classes": s.used,
            "neighbour_rebuilds": s.rebuilds,
            "threads": s.threads,
            "preset": s.params.get("name", ""),
            **({"params_provenance": s.params["provenance"]} if "provenance" in s.params else {}),
            # the full resolved parameter set this run used: a valid --params file (asphalt-dem params)
            "params": _json_safe(copy.deepcopy(s.params)),
        }

    def curve(self):
        return np.array(self.disp) * 1e3, np.array(self.force) * 1e-3


def _json_safe(d):
    """The parameter set with an infinite strength (an unbreakable bond) written as the string "inf", which
    strict JSON can hold and load_params reads back as infinity."""
    if isinstance(d, dict):
        return {k: _json_safe(v) for k, v in d.items()}
    if isinstance(d, list):
        return [_json_safe(v) for v in d]
    if isinstance(d, float) and math.isinf(d):
        return "inf" if d > 0 else "-inf"
    return d


def write_curve(path, d_mm, f_kN):
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            fh.write("displacement_mm,load_kN\n")
            for a, b in zip(d_mm, f_kN):
                fh.write(f"{a:.6g},{b:.6g}\n")


def write_breaks(path, breaks, time_scale):
    """Every broken bond: simulated and lab-equivalent time, place (mm), mode and contact class."""
    with atomic_path(path) as tmp:
        with open(tmp, "w") as fh:
            fh.write("time_s,lab_time_s,x_mm,y_mm,mode,class\n")
            for t, x, y, m, c in zip(breaks["time_s"], breaks["x_m"], breaks["y_m"], breaks["mode"], breaks["class"]):
                fh.write(f"{t:.6g},{t * time_scale:.6g},{x * 1e3:.4f},{y * 1e3:.4f},"
                         f"{'tensile' if m == 1 else 'shear'},{prm.CLASSES[c]}\n")


def _fingerprint(spec, params, opts):
    h = hashlib.sha256()
    for a in (spec.x_mm, spec.y_mm, spec.r_mm, spec.phase, spec.grain):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(json.dumps(params, sort_keys=True, default=str).encode())
    h.update(json.dumps(opts, sort_keys=True, default=str).encode())
    return h.hexdigest()


def save_checkpoint(path, run, fp):
    st = run.sys.state()
    st["disp"] = np.array(run.disp)
    st["force"] = np.array(run.force)
    st["peak_i"] = np.asarray(run.peak_i)
    st["fingerprint"] = np.asarray(fp)
    st["wall_s"] = np.asarray(run.wall_s)
    st["time_scale"] = np.asarray(run.time_scale)
    sn = run.initial_snapshot() if run.snaps else None
    if sn is not None:
        for k, v in sn.items():
            st["snap_" + k] = np.asarray(v)
    with atomic_path(path, suffix=".npz") as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **st)


def load_checkpoint(path, run, fp):
    z = np.load(path, allow_pickle=False)
    if str(z["fingerprint"]) != fp:
        raise InputError("the checkpoint belongs to another specimen, parameter set or option set", path=path,
                         fix="run without --resume (or with the same specimen and options), or delete it")
    run.sys.restore(z)
    run.disp = list(z["disp"])
    run.force = list(z["force"])
    run.peak_i = int(z["peak_i"])
    run.wall_s = float(z["wall_s"])
    if "snap_pos" in z.files:
        run.snaps = [{k[5:]: (z[k][()] if z[k].ndim == 0 else z[k]) for k in z.files if k.startswith("snap_")}]


def measured_errors(sim_d, sim_f, curves):
    """Per measured specimen: errors of peak load, initial stiffness, displacement at peak, curve RMS."""
    out = {}

    def feats(d, f):
        i = int(np.argmax(f))
        pk = f[i]
        m = (np.arange(len(f)) <= i) & (f >= 0.1 * pk) & (f <= 0.4 * pk)
        k = float(np.polyfit(d[m], f[m], 1)[0]) if np.count_nonzero(m) >= 2 else float("nan")
        return pk, d[i], k

    spk, sdp, sk = feats(sim_d, sim_f)
    for c in curves:
        d = np.asarray(c.displacement_mm, float)
        f = np.asarray(c.load_kN, float)
        o = np.argsort(d, kind="stable")
        d, f = d[o], f[o]
        mpk, mdp, mk = feats(d, f)
        hi = min(d.max(), sim_d.max())
        m = (d >= 0) & (d <= hi)
        rms = float(np.sqrt(np.mean((np.interp(d[m], sim_d, sim_f) - f[m]) ** 2))) if m.any() else float("nan")

        def pct(a, b):
            return float(100.0 * (a - b) / b) if b and math.isfinite(b) and math.isfinite(a) else None

        out[str(c.specimen)] = {
            "measured_peak_load_kN": float(mpk), "peak_load_error_pct": pct(spk, mpk),
            "measured_initial_stiffness_kN_mm": mk, "initial_stiffness_error_pct": pct(sk, mk),
            "measured_displacement_at_peak_mm": float(mdp), "displacement_at_peak_error_mm": float(sdp - mdp),
            "displacement_at_peak_error_pct": pct(sdp, mdp),
            "curve_rms_kN": rms, "curve_rms_pct_of_peak": float(100 * rms / mpk) if mpk else None,
            "compared_up_to_mm": float(hi)}
    return {"simulated_initial_stiffness_kN_mm": sk, "specimens": out}


def run_itt(spec, out_dir=None, *, params=None, preset=None, params_path=None, rate_mm_min=1.0, measured=None,
            resume=False, progress=True, checkpoint_every_s=15.0, pictures=True, source="specimen", **opts):
    """Run an ITT; write curve.csv, summary.json, pictures and checkpoints into ``out_dir`` (if given).

    Returns (summary dict, IttRun). ``measured``: a list of asphalt_dem.measurements.IttCurve.
    """
    if params is None:
        params = prm.load_params(preset=preset, path=params_path)
    t0 = time.perf_counter()
    run = IttRun(spec, params, rate_mm_min=rate_mm_min, source=source, **opts)
    out = Path(out_dir) if out_dir is not None else None
    ckpt = out / "checkpoint.npz" if out is not None else None
    fp = _fingerprint(spec, params, {"rate": rate_mm_min, **{k: v for k, v in opts.items() if k not in ("threads", "max_steps")}})
    if resume and ckpt is not None and ckpt.exists():
        load_checkpoint(ckpt, run, fp)
    bar = None
    if progress:
        from tqdm import tqdm

        import sys

        # a log file (not a terminal) gets an update every 10 s rather than a carriage-return stream
        bar = tqdm(total=round(run.max_travel * 1e3, 3), unit="mm", desc="ITT plate travel", leave=False,
                   mininterval=0.2 if sys.stderr.isatty() else 10.0,
                   bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} mm [{elapsed}<{remaining}] {postfix}")
    last_ck = time.perf_counter()
    wall0 = run.wall_s
    try:
        while not run.done:
            run.advance(5)
            run.wall_s = wall0 + time.perf_counter() - t0
            if bar is not None:
                bar.n = round(min(run.disp[-1], run.max_travel) * 1e3, 3)
                bar.set_postfix_str(f"load {run.force[-1] * 1e-3:.3f} kN, peak {run.force[run.peak_i] * 1e-3:.3f} kN",
                                    refresh=False)
                bar.update(0)  # redraws only when mininterval has passed
            if ckpt is not None and time.perf_counter() - last_ck > checkpoint_every_s:
                save_checkpoint(ckpt, run, fp)
                write_curve(out / "curve.csv", *run.curve())
                last_ck = time.perf_counter()
    except SimulationError as e:
        if out is not None:
            write_curve(out / "curve.csv", *run.curve())
            msg = f"{e}; the last good checkpoint is {ckpt}" if ckpt.exists() else str(e)
            raise SimulationError(msg) from None
        raise
    except KeyboardInterrupt:
        if out is not None:
            write_curve(out / "curve.csv", *run.curve())
        raise
    finally:
        if bar is not None:
            bar.close()
    run.wall_s = wall0 + time.perf_counter() - t0
    summ = run.summary()
    d_mm, f_kN = run.curve()
    if measured:
        summ["measured"] = measured_errors(d_mm, f_kN, measured)
    if out is not None:
        write_curve(out / "curve.csv", d_mm, f_kN)
        write_breaks(out / "breaks.csv", run.sys.breaks(), run.time_scale)
        if pictures:
            from . import plots

            plots.all_pictures(out, run, measured)
        write_json(out / "summary.json", summ)
        save_checkpoint(ckpt, run, fp)
    return summ, run
