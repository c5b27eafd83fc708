import numpy as np

from dem2d.engine import System
from asphalt_dem.specimen_io import Specimen

BURGERS = dict(law="burgers", Kmn=1e6, Cmn=2e5, Kkn=5e5, Ckn=5e4, Kms=8e5, Cms=1.5e5, Kks=4e5, Cks=3e4)
SPRING_BURGERS = dict(BURGERS, law="spring+burgers", Kn=3e6, Ks=2e6)
ELASTIC = {"name": "elastic", "damping": 0.7, "density_kg_m3": {"aggregate": 2650.0},
           "plate": {"friction": 0.5, "stiffness_factor": 2.0},
           "classes": {"agg_same": {"law": "linear", "kn": 1e10, "ks": 4e9}}}


def two_disk(law_params, r=1e-3, rho=1000.0, damping=0.0):
    """Two mortar disks in contact along x, plates far away, thickness 1 m (contact = per-metre values)."""
    sp = Specimen(x_mm=np.array([0.0, 2 * r * 1e3]), y_mm=np.zeros(2), r_mm=np.full(2, r * 1e3),
                  phase=np.array([1, 1]), grain=np.array([-1, -1]), pixel_mm=1.0, diameter_mm=10.0,
                  thickness_mm=1000.0, center_px=np.zeros(2))
    p = {"classes": {"mortar": law_params}, "density_kg_m3": {"mortar": rho}, "damping": damping}
    return System(sp, p, require_phases=False, plates=False, threads=1)


def drive_two_disk(s, path, energies=False):
    """Drive a fixed two-disk contact (from ``two_disk``, both disks fixed) through a path of total
    displacements: ``path`` is a sequence of (opening_m, slip_m) targets reached by straight segments of
    ``n`` steps each, given as (opening, slip, n). Opening moves disk 1 along +x; slip spins disk 1 (no
    change of geometry). Returns arrays opening, slip, T (tension, = −fn), S (= fs), kap, bonded flag, the
    cohesive opening dn and slip ds (and fracture_J if ``energies``), one row per step."""
    r = s.rad[1]
    rows = []
    un = s.pos[1, 0] - s.pos[0, 0] - s.rad[0] - s.rad[1]
    us = 0.0
    for u_to, s_to, n in path:
        vn = (u_to - un) / (n * s.dt)
        vs = (s_to - us) / (n * s.dt)
        s.vel[1, 0] = vn
        s.angv[1] = -vs / r  # dus = -(w_i r_i + w_j r_j) dt with the normal along +x
        for _ in range(n):
            s.step(1)
            us += vs * s.dt
            un = s.pos[1, 0] - s.pos[0, 0] - s.rad[0] - s.rad[1]
            rows.append((un, us, -s.fn[0], s.fs[0], s.kap[0], s.cflag[0], s.dn[0], s.ds[0],
                         s.energies()["fracture_J"] if energies else 0.0))
        s.vel[1, 0] = 0.0
        s.angv[1] = 0.0
    a = np.array(rows)
    return {"un": a[:, 0], "us": a[:, 1], "T": a[:, 2], "S": a[:, 3], "kap": a[:, 4], "bonded": a[:, 5] == 1,
            "dn": a[:, 6], "ds": a[:, 7], "fracture_J": a[:, 8]}


def area(x, y, x0=0.0, y0=0.0):
    """Trapezoidal area under y(x), starting from (x0, y0)."""
    x = np.concatenate([[x0], x])
    y = np.concatenate([[y0], y])
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))
