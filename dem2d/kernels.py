"""numba kernels of the 2D DEM: the time-step loop (contacts, plates, integration), neighbour search.

Layout (structure of arrays, float64 positions: a step's displacement is far below float32 resolution):
particles ``pos[N,2]``, ``vel[N,2]``, ``angv[N]``, ``rad[N]``, ``minv[N]`` (1/mass), ``iinv[N]``;
contacts ``ci, cj`` (int32, sorted by i then j), ``ccls`` (class id), ``cflag`` (1 bonded, 0 frictional,
-1 unused), per-contact state ``fn`` (normal force, compression positive), ``fs`` (shear force), ``ukn[S, M]``,
``uks[S, M]`` (the law's internal states per direction, state-major; S = 1 where every class row has the
one-state form, else NSTATE_MAX = 4; for a frictional contact ``ukn[0, c]`` is its reference overlap).
Class parameters are rows of ``P`` (columns named in params: ``C_*``), the law's rheology.discrete row per
direction from ``C_ROW_N`` and ``C_ROW_S``: the kernel steps every linear law by its row and never branches
on the law (contacts/__init__.py); ``C_ONE`` picks the one-state straight line or the unrolled 4-state step.

Race freedom: contacts are split into contiguous chunks (one per thread, ``chunk``); chunk k adds its
forces to its own buffer ``fbuf[k]``; the integration pass sums the buffers per particle. Chunk k touches
only the disks ``plo[k] .. phi[k]`` (contacts are sorted by i: the ranges overlap only at the seams), so the integration reads and
clears only those entries of its buffer (the others stay zero; skipping them changes no sum). Serial and
parallel runs differ only in the order of these sums (round-off). Each step is two parallel regions (the
contact chunks, then the disk ranges ``pch``), one iteration per thread, with no parfor reduction (per-chunk
sums in ``acc``); how idle threads wait between them is set once for the package in asphalt_dem/jit.py.
"""
import math

# The OpenMP wait policy (a short spin, then sleep) and the absence of thread binding are set once for
# both DEMs in asphalt_dem/jit.py, which every kernel module imports before numba starts its threads.
import numpy as np
from numba import prange

from asphalt_dem.jit import njit, pnjit

from .contacts.softening import C_DCN, C_DCS, C_P, C_PSI, C_SHAPE, C_XEND, soft_step
from .contacts import NSTATE_MAX
from .params import C_CORE, C_KN, C_ONE, C_KS, C_MU, C_ROW_N as RN, C_ROW_S as RS, C_TN, C_TS

assert NSTATE_MAX == 4  # run_steps steps the rows that are not one-state over 4 states, unrolled

# wall/scalar state vector ``W`` (float64):
W_YTOP, W_YBOT, W_VTOP, W_VBOT, W_KW, W_KSW, W_MUW, W_DAMP, W_TIME, W_FTOP, W_FBOT, W_HASEXT = range(12)
# (W_HASEXT: 1.0 when some external force fext is non-zero, set by the engine before each call)
NW = 12
# accumulators ``A`` (float64): plate work, damping work, contact work, wall-spring work (friction etc.)
# A_FRACT: work done on the cohesive elements of softening bonds (contacts/softening.py)
A_PLATE, A_DAMP, A_CONTACT, A_WALLFRIC, A_MAXV2, A_EXT, A_FSUM, A_NSUM, A_FRACT = range(9)
NA = 9
# per-chunk partial sums of one step ``acc[chunk, NACC]`` (scratch, written by each region's own thread)
ACC_CONTACT, ACC_FRACT, ACC_FTOP, ACC_FBOT, ACC_DAMP, ACC_PLATE, ACC_WALLFRIC, ACC_MAXV2, ACC_EXT = range(9)
NACC = 9


@njit(inline="always")
def _plate_shear(s0, dus, ksw, cap):
    """Plate–disk tangential spring after a slip increment ``dus``, held to the Coulomb limit ``cap``;
    returns (new shear force, work of the step by the trapezoidal rule)."""
    s1 = s0 - ksw * dus
    if s1 > cap:
        s1 = cap
    elif s1 < -cap:
        s1 = -cap
    return s1, -0.5 * (s0 + s1) * dus


def _make_run_steps(rows):
    """The step loop, compiled twice from this one source: ``rows=False`` for a table whose every class row
    has the one-state form (params.C_ONE: linear, burgers, spring+burgers — the branch for the other rows is
    compiled out), ``rows=True`` for any table (the class's C_ONE picks the straight line or the unrolled
    NSTATE_MAX-state step per contact). ``rows`` is a closure constant: numba folds it (and caches both)."""

    @pnjit()
    def run_steps(nsteps, dt, pos, vel, angv, rad, minv, iinv, ci, cj, ccls, cflag, fn, fs, ukn, uks, P,
                  chunk, plo, phi, pch, fbuf, acc, W, fsw, brk_t, brk_x, brk_y, brk_mode, A, fext, dn, ds, kap):
        """Advance ``nsteps`` explicit steps. Forces at x^n from v^(n-1/2); then v^(n+1/2), x^(n+1).

        ``dn, ds, kap``: per-contact state of softening bonds (cohesive opening, slip, damage κ; zero otherwise).
        Two parallel regions per step, one iteration per thread each: contact chunk k, then the disks
        ``pch[k] .. pch[k+1] - 1``; each writes its sums (works, plate forces, largest speed) into its own row
        of ``acc`` [chunks, NACC] (no parfor reductions, nothing allocated per step), added up serially after
        the regions in chunk order."""
        nch = chunk.size - 1
        u0n = ukn[0]  # state 0 of every contact, contiguous (the one-state laws' and the frictional contacts')
        u0s = uks[0]
        for _ in range(nsteps):
            t = W[W_TIME]
            for k in prange(nch):
                wc = 0.0
                wf = 0.0
                for c in range(chunk[k], chunk[k + 1]):
                    fl = cflag[c]
                    if fl < 0:
                        continue
                    i = ci[c]
                    j = cj[c]
                    dx = pos[j, 0] - pos[i, 0]
                    dy = pos[j, 1] - pos[i, 1]
                    d = math.sqrt(dx * dx + dy * dy)
                    if d <= 0.0:  # coincident centres: no direction; cannot arise from a lattice, skip safely
                        continue
                    nx = dx / d
                    ny = dy / d
                    tx = -ny
                    ty = nx
                    vrx = vel[j, 0] - vel[i, 0]
                    vry = vel[j, 1] - vel[i, 1]
                    w = angv[i] * rad[i] + angv[j] * rad[j]
                    dun = -(vrx * nx + vry * ny) * dt
                    dus = (vrx * tx + vry * ty - w) * dt
                    q = ccls[c]
                    fn0 = fn[c]
                    fs0 = fs[c]
                    fc0 = 0.0
                    fc1 = 0.0
                    if fl == 1:
                        # the law's trial forces: F⁺ = a_du·Δu + a_f·F + Σₑ aₑ·uₑ (rheology.discrete rows)
                        one = P[q, C_ONE] != 0.0 if rows else True
                        if one:
                            # one-state form (linear, burgers, spring+burgers: n_states ≤ 1, h = 0; params.C_ONE):
                            # straight-line code on the rows' numbers, state stepped here as well (u⁺ = b·u +
                            # g·(F⁺ + F)); a zero-state row has a = b = g = 0 and its u stays 0
                            u0 = u0n[c]
                            v0 = u0s[c]
                            fn1 = P[q, RN + 1] * dun + P[q, RN + 3] * u0 + P[q, RN + 2] * fn0
                            fs1 = P[q, RS + 1] * dus + P[q, RS + 3] * v0 + P[q, RS + 2] * fs0
                            ukn1 = P[q, RN + 4] * u0 + P[q, RN + 5] * (fn1 + fn0)
                            uks1 = P[q, RS + 4] * v0 + P[q, RS + 5] * (fs1 + fs0)
                        else:
                            # any other row (gk:N, burgers+network, ...): all NSTATE_MAX states, unrolled (the
                            # engine keeps NSTATE_MAX states per contact then; unused ones have zero coefficients
                            # and stay 0). No loops in the contact loop: a loop even in a branch that is never
                            # taken cost the one-state classes ~5 % (bench/dem2d.py, docs/dem2d.md)
                            ukn1 = 0.0
                            uks1 = 0.0
                            fn1 = (P[q, RN + 1] * dun + P[q, RN + 2] * fn0 + P[q, RN + 3] * ukn[0, c]
                                   + P[q, RN + 7] * ukn[1, c] + P[q, RN + 11] * ukn[2, c] + P[q, RN + 15] * ukn[3, c])
                            fs1 = (P[q, RS + 1] * dus + P[q, RS + 2] * fs0 + P[q, RS + 3] * uks[0, c]
                                   + P[q, RS + 7] * uks[1, c] + P[q, RS + 11] * uks[2, c] + P[q, RS + 15] * uks[3, c])
                        # the displacement increments the law takes (less the cohesive element's, below)
                        dul_n = dun
                        dul_s = dus
                        mode = 0
                        wk = 0.0
                        if P[q, C_SHAPE] != 0.0 and (kap[c] > 0.0 or -fn1 > P[q, C_TN] or abs(fs1) > P[q, C_TS] or (
                                P[q, C_P] < 1e200 and (max(-fn1, 0.0) / P[q, C_TN]) ** P[q, C_P]
                                + (abs(fs1) / P[q, C_TS]) ** P[q, C_P] > 1.0)):
                            # softening bond, damaged or at its onset: cohesive element in series with the law
                            # (an intact one inside its onset surface keeps the law's forces: no call)
                            fs_tr = fs1
                            fn1, fs1, dn1, ds1, kap1, broken, smode, wk = soft_step(
                                fn0, fs0, fn1, fs1, dn[c], ds[c], kap[c], P[q, RN + 1], P[q, RS + 1], P[q, C_TN],
                                P[q, C_TS], P[q, C_DCN], P[q, C_DCS], P[q, C_SHAPE], P[q, C_P], P[q, C_XEND],
                                P[q, C_PSI])
                            # the law carries the series force; its states step with the corrected force and
                            # the increment less the element's opening (where the element did not move, the
                            # force is the law's own: the bond stays bitwise the brittle one)
                            dul_n = dun + (dn1 - dn[c])
                            dul_s = dus - (ds1 - ds[c])
                            if one:
                                ukn1 = P[q, RN + 4] * u0n[c] + P[q, RN + 5] * (fn1 + fn0)
                                uks1 = P[q, RS + 4] * u0s[c] + P[q, RS + 5] * (fs1 + fs0)
                            dn[c] = dn1
                            ds[c] = ds1
                            kap[c] = kap1
                            if broken:
                                mode = smode
                                # friction takes over from the law's trial shear (capped below), as at a
                                # brittle break: G = G_min is then the brittle bond, also in compression
                                fs1 = fs_tr
                        elif -fn1 > P[q, C_TN]:
                            mode = 1  # tensile
                        elif abs(fs1) > P[q, C_TS]:
                            mode = 2  # shear
                        # the hard core in parallel (contacts/core.py): elastic beyond h·r_min
                        if P[q, C_CORE] < 1e200:
                            rmn = rad[i] if rad[i] < rad[j] else rad[j]
                            ovc = rad[i] + rad[j] - d - P[q, C_CORE] * rmn
                            if ovc > 0.0:
                                fc1 = P[q, C_KN] * ovc
                            if ovc - dun > 0.0:
                                fc0 = P[q, C_KN] * (ovc - dun)
                        if mode > 0:
                            fn1 += fc1  # the frictional contact takes over the whole force
                            fc1 = 0.0
                            cflag[c] = 0
                            brk_t[c] = t
                            brk_mode[c] = mode
                            brk_x[c] = pos[i, 0] + nx * rad[i]
                            brk_y[c] = pos[i, 1] + ny * rad[i]
                            # the frictional contact takes over at the current geometry and force: its
                            # reference overlap ov0 (kept in state 0 of ukn) makes the normal force continuous
                            # (a viscous bond has crept: k_el × geometric overlap would jump far above it)
                            ov = rad[i] + rad[j] - d
                            if fn1 > 0.0:
                                ukn1 = ov - fn1 / P[q, C_KN]
                            else:
                                fn1 = 0.0
                                ukn1 = ov
                            uks1 = 0.0
                            if not one:  # (a one-state row never writes states 1..)
                                ukn[1, c] = 0.0
                                ukn[2, c] = 0.0
                                ukn[3, c] = 0.0
                                uks[1, c] = 0.0
                                uks[2, c] = 0.0
                                uks[3, c] = 0.0
                            cap = P[q, C_MU] * fn1
                            if fs1 > cap:
                                fs1 = cap
                            elif fs1 < -cap:
                                fs1 = -cap
                        elif not one:
                            # the states: uₑ⁺ = bₑ·uₑ + gₑ·(F⁺ + F) + hₑ·Δu (state 0 into ukn1, uks1)
                            sf = fn1 + fn0
                            ukn1 = P[q, RN + 4] * ukn[0, c] + P[q, RN + 5] * sf + P[q, RN + 6] * dul_n
                            ukn[1, c] = P[q, RN + 8] * ukn[1, c] + P[q, RN + 9] * sf + P[q, RN + 10] * dul_n
                            ukn[2, c] = P[q, RN + 12] * ukn[2, c] + P[q, RN + 13] * sf + P[q, RN + 14] * dul_n
                            ukn[3, c] = P[q, RN + 16] * ukn[3, c] + P[q, RN + 17] * sf + P[q, RN + 18] * dul_n
                            sf = fs1 + fs0
                            uks1 = P[q, RS + 4] * uks[0, c] + P[q, RS + 5] * sf + P[q, RS + 6] * dul_s
                            uks[1, c] = P[q, RS + 8] * uks[1, c] + P[q, RS + 9] * sf + P[q, RS + 10] * dul_s
                            uks[2, c] = P[q, RS + 12] * uks[2, c] + P[q, RS + 13] * sf + P[q, RS + 14] * dul_s
                            uks[3, c] = P[q, RS + 16] * uks[3, c] + P[q, RS + 17] * sf + P[q, RS + 18] * dul_s
                        u0n[c] = ukn1
                        u0s[c] = uks1
                        wf += wk
                    else:
                        ov = rad[i] + rad[j] - d - u0n[c]  # state 0: reference overlap (0 for a new contact)
                        if ov <= 0.0:
                            fn1 = 0.0
                            fs1 = 0.0
                        else:
                            fn1 = P[q, C_KN] * ov
                            fs1 = fs0 + P[q, C_KS] * dus
                            cap = P[q, C_MU] * fn1
                            if fs1 > cap:
                                fs1 = cap
                            elif fs1 < -cap:
                                fs1 = -cap
                    wc += 0.5 * (fn0 + fn1 + fc0 + fc1) * dun + 0.5 * (fs0 + fs1) * dus
                    fn[c] = fn1  # (a bonded contact keeps its law's force; the core's follows from the geometry)
                    fs[c] = fs1
                    fx = -(fn1 + fc1) * nx + fs1 * tx  # force on i
                    fy = -(fn1 + fc1) * ny + fs1 * ty
                    fbuf[k, i, 0] += fx
                    fbuf[k, i, 1] += fy
                    fbuf[k, i, 2] += rad[i] * fs1
                    fbuf[k, j, 0] -= fx
                    fbuf[k, j, 1] -= fy
                    fbuf[k, j, 2] += rad[j] * fs1
                acc[k, ACC_CONTACT] = wc
                acc[k, ACC_FRACT] = wf
            ytop = W[W_YTOP]
            ybot = W[W_YBOT]
            vtop = W[W_VTOP]
            vbot = W[W_VBOT]
            kw = W[W_KW]
            ksw = W[W_KSW]
            muw = W[W_MUW]
            alpha = W[W_DAMP]
            hasext = W[W_HASEXT] != 0.0
            for k in prange(nch):
                ftop_k = 0.0
                fbot_k = 0.0
                wdamp_k = 0.0
                wplate_k = 0.0
                wfric_k = 0.0
                vmax2_k = 0.0
                wext_k = 0.0
                for i in range(pch[k], pch[k + 1]):
                    fx = 0.0
                    fy = 0.0
                    tq = 0.0
                    for kk in range(nch):
                        if i >= plo[kk] and i <= phi[kk]:
                            fx += fbuf[kk, i, 0]
                            fy += fbuf[kk, i, 1]
                            tq += fbuf[kk, i, 2]
                            fbuf[kk, i, 0] = 0.0
                            fbuf[kk, i, 1] = 0.0
                            fbuf[kk, i, 2] = 0.0
                    ex = 0.0
                    ey = 0.0
                    if hasext:  # (most runs have none: skip the reads)
                        ex = fext[i, 0]
                        ey = fext[i, 1]
                    fx += ex
                    fy += ey
                    r = rad[i]
                    # top plate (surface at ytop, pushes down), bottom plate (at ybot, pushes up)
                    ov = pos[i, 1] + r - ytop
                    if ov > 0.0:
                        f = kw * ov
                        fy -= f
                        ftop_k += f
                        wplate_k += -f * vtop * dt
                        s1, dw = _plate_shear(fsw[i, 0], (vel[i, 0] - angv[i] * r) * dt, ksw, muw * f)
                        wfric_k += dw
                        fsw[i, 0] = s1
                        fx += s1
                        tq -= r * s1
                    elif fsw[i, 0] != 0.0:  # (no store where it is zero already: saves bandwidth)
                        fsw[i, 0] = 0.0
                    ov = ybot - (pos[i, 1] - r)
                    if ov > 0.0:
                        f = kw * ov
                        fy += f
                        fbot_k += f
                        wplate_k += f * vbot * dt
                        s1, dw = _plate_shear(fsw[i, 1], (vel[i, 0] + angv[i] * r) * dt, ksw, muw * f)
                        wfric_k += dw
                        fsw[i, 1] = s1
                        fx += s1
                        tq += r * s1
                    elif fsw[i, 1] != 0.0:  # (no store where it is zero already: saves bandwidth)
                        fsw[i, 1] = 0.0
                    # local (non-viscous) damping: F - alpha |F| sign(v)
                    vx = vel[i, 0]
                    vy = vel[i, 1]
                    om = angv[i]
                    if alpha > 0.0:
                        # sign(v) without branches: the signs of neighbouring disks' velocities (spin above all)
                        # are unpredictable, and mispredicted branches tripled the cost of this pass (measured)
                        dfx = -alpha * abs(fx) * ((vx > 0.0) * 1.0 - (vx < 0.0) * 1.0)
                        dfy = -alpha * abs(fy) * ((vy > 0.0) * 1.0 - (vy < 0.0) * 1.0)
                        dtq = -alpha * abs(tq) * ((om > 0.0) * 1.0 - (om < 0.0) * 1.0)
                        fx += dfx
                        fy += dfy
                        tq += dtq
                    else:
                        dfx = 0.0
                        dfy = 0.0
                        dtq = 0.0
                    vx1 = vx + fx * minv[i] * dt
                    vy1 = vy + fy * minv[i] * dt
                    om1 = om + tq * iinv[i] * dt
                    wdamp_k += -(dfx * 0.5 * (vx + vx1) + dfy * 0.5 * (vy + vy1) + dtq * 0.5 * (om + om1)) * dt
                    wext_k += (ex * vx1 + ey * vy1) * dt
                    vel[i, 0] = vx1
                    vel[i, 1] = vy1
                    angv[i] = om1
                    pos[i, 0] += vx1 * dt
                    pos[i, 1] += vy1 * dt
                    vmax2_k = max(vmax2_k, vx1 * vx1 + vy1 * vy1)
                acc[k, ACC_FTOP] = ftop_k
                acc[k, ACC_FBOT] = fbot_k
                acc[k, ACC_DAMP] = wdamp_k
                acc[k, ACC_PLATE] = wplate_k
                acc[k, ACC_WALLFRIC] = wfric_k
                acc[k, ACC_MAXV2] = vmax2_k
                acc[k, ACC_EXT] = wext_k
            ftop = 0.0
            fbot = 0.0
            vmax2 = 0.0
            for k in range(nch):
                ftop += acc[k, ACC_FTOP]
                fbot += acc[k, ACC_FBOT]
                vmax2 = max(vmax2, acc[k, ACC_MAXV2])
                A[A_PLATE] += acc[k, ACC_PLATE]
                A[A_DAMP] += acc[k, ACC_DAMP]
                A[A_CONTACT] += acc[k, ACC_CONTACT]
                A[A_FRACT] += acc[k, ACC_FRACT]
                A[A_WALLFRIC] += acc[k, ACC_WALLFRIC]
                A[A_EXT] += acc[k, ACC_EXT]
            W[W_YTOP] = ytop + vtop * dt
            W[W_YBOT] = ybot + vbot * dt
            W[W_TIME] = t + dt
            W[W_FTOP] = ftop
            W[W_FBOT] = fbot
            A[A_FSUM] += 0.5 * (ftop + fbot)  # for the load averaged over a chunk of steps
            A[A_NSUM] += 1.0
            if vmax2 > A[A_MAXV2]:
                A[A_MAXV2] = vmax2
        return 0

    return run_steps


#: the step loop for tables of one-state rows only, and for any table (engine.System picks by params.n_states)
run_steps = _make_run_steps(False)
run_steps_rows = _make_run_steps(True)


@njit(fastmath=False)
def max_overlap(pos, rad, ci, cj):
    """Largest (r_i + r_j - d) / min(r_i, r_j) over the contact list (0 for none): the blow-up check after
    each call of run_steps (numpy took 1.7 ms for 32,000 contacts, serial; without fastmath it rounds as
    numpy does)."""
    m = 0.0
    for c in range(ci.size):
        i = ci[c]
        j = cj[c]
        d = math.hypot(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1])
        ov = (rad[i] + rad[j] - d) / min(rad[i], rad[j])
        if c == 0 or ov > m or ov != ov:
            m = ov
    return m


@njit(fastmath=False)
def max_displacement(pos, pos0):
    """Largest |pos - pos0| (the neighbour-list check), rounded as numpy does."""
    m = 0.0
    for i in range(pos.shape[0]):
        dx = pos[i, 0] - pos0[i, 0]
        dy = pos[i, 1] - pos0[i, 1]
        m = max(m, dx * dx + dy * dy)
    return math.sqrt(m)


@njit()
def find_pairs(pos, rad, reach):
    """All pairs i<j with centre distance < r_i + r_j + reach, by a cell list; sorted by (i, j)."""
    N = pos.shape[0]
    rmax = 0.0
    for i in range(N):
        if rad[i] > rmax:
            rmax = rad[i]
    h = 2.0 * rmax + reach
    xmin = pos[0, 0]
    ymin = pos[0, 1]
    xmax = xmin
    ymax = ymin
    for i in range(N):
        xmin = min(xmin, pos[i, 0])
        xmax = max(xmax, pos[i, 0])
        ymin = min(ymin, pos[i, 1])
        ymax = max(ymax, pos[i, 1])
    nx = int((xmax - xmin) / h) + 1
    ny = int((ymax - ymin) / h) + 1
    cell = np.empty(N, np.int64)
    count = np.zeros(nx * ny + 1, np.int64)
    for i in range(N):
        cx = int((pos[i, 0] - xmin) / h)
        cy = int((pos[i, 1] - ymin) / h)
        cell[i] = cy * nx + cx
        count[cell[i] + 1] += 1
    for c in range(nx * ny):
        count[c + 1] += count[c]
    order = np.empty(N, np.int64)
    fill = count[:-1].copy()
    for i in range(N):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    cap = 8 * N + 16
    pi = np.empty(cap, np.int32)
    pj = np.empty(cap, np.int32)
    m = 0
    buf = np.empty(64, np.int64)
    for i in range(N):
        cx = int((pos[i, 0] - xmin) / h)
        cy = int((pos[i, 1] - ymin) / h)
        nb = 0
        for oy in range(-1, 2):
            yy = cy + oy
            if yy < 0 or yy >= ny:
                continue
            for ox in range(-1, 2):
                xx = cx + ox
                if xx < 0 or xx >= nx:
                    continue
                c = yy * nx + xx
                for s in range(count[c], count[c + 1]):
                    j = order[s]
                    if j <= i:
                        continue
                    dx = pos[j, 0] - pos[i, 0]
                    dy = pos[j, 1] - pos[i, 1]
                    lim = rad[i] + rad[j] + reach
                    if dx * dx + dy * dy < lim * lim:
                        if nb == buf.size:
                            nbuf = np.empty(2 * buf.size, np.int64)
                            nbuf[:nb] = buf[:nb]
                            buf = nbuf
                        buf[nb] = j
                        nb += 1
        srt = np.sort(buf[:nb])
        if m + nb > cap:
            cap = 2 * (m + nb)
            npi = np.empty(cap, np.int32)
            npj = np.empty(cap, np.int32)
            npi[:m] = pi[:m]
            npj[:m] = pj[:m]
            pi = npi
            pj = npj
        for s in range(nb):
            pi[m] = i
            pj[m] = srt[s]
            m += 1
    return pi[:m].copy(), pj[:m].copy()


@njit()
def merge_pairs(oi, oj, oflag, ni, nj):
    """Union of old contacts that must stay (bonded, or still in the new list) and the new pairs.

    Returns (index into old or -1, i, j) for each merged contact, sorted by (i, j)."""
    no = oi.size
    nn = ni.size
    src = np.empty(no + nn, np.int64)
    mi = np.empty(no + nn, np.int32)
    mj = np.empty(no + nn, np.int32)
    a = 0
    b = 0
    m = 0
    while a < no or b < nn:
        if b >= nn or (a < no and (oi[a] < ni[b] or (oi[a] == ni[b] and oj[a] < nj[b]))):
            if oflag[a] == 1:
                src[m] = a
                mi[m] = oi[a]
                mj[m] = oj[a]
                m += 1
            a += 1
        elif a >= no or (ni[b] < oi[a] or (ni[b] == oi[a] and nj[b] < oj[a])):
            src[m] = -1
            mi[m] = ni[b]
            mj[m] = nj[b]
            m += 1
            b += 1
        else:  # same pair: keep the old state
            src[m] = a
            mi[m] = oi[a]
            mj[m] = oj[a]
            m += 1
            a += 1
            b += 1
    return src[:m].copy(), mi[:m].copy(), mj[:m].copy()
