"""numba kernels of the 2D DEM: the time-step loop (contacts, plates, integration), neighbour search.

Layout (structure of arrays, float64 positions: a step's displacement is far below float32 resolution):
particles ``pos[N,2]``, ``vel[N,2]``, ``angv[N]``, ``rad[N]``, ``minv[N]`` (1/mass), ``iinv[N]``;
contacts ``ci, cj`` (int32, sorted by i then j), ``ccls`` (class id), ``cflag`` (1 bonded, 0 frictional,
-1 unused), per-contact state ``fn`` (normal force, compression positive), ``fs`` (shear force), ``ukn``,
``uks`` (Kelvin displacements; for a frictional contact ``ukn`` is its reference overlap). Class parameters are rows of ``P`` (see params.NCOL).

Race freedom: contacts are split into contiguous chunks (one per thread, ``chunk``); chunk k adds its
forces to its own buffer ``fbuf[k]``; the integration pass sums the buffers per particle. Chunk k touches
only the disks ``plo[k] .. phi[k]`` (contacts are sorted by i: the ranges overlap only at the seams), so the integration reads and
clears only those entries of its buffer (the others stay zero; skipping them changes no sum). Serial and
parallel runs differ only in the order of these sums (round-off).
"""
import math

# The OpenMP wait policy (a short spin, then sleep) and the absence of thread binding are set once for
# both DEMs in asphalt_dem/jit.py, which every kernel module imports before numba starts its threads.
import numpy as np
from numba import prange

from asphalt_dem.jit import njit, pnjit

from .contacts import law_step  # noqa: E402
from .contacts.softening import soft_step  # noqa: E402

# wall/scalar state vector ``W`` (float64):
W_YTOP, W_YBOT, W_VTOP, W_VBOT, W_KW, W_KSW, W_MUW, W_DAMP, W_TIME, W_FTOP, W_FBOT, W_HASEXT = range(12)
# (W_HASEXT: 1.0 when some external force fext is non-zero, set by the engine before each call)
NW = 12
# accumulators ``A`` (float64): plate work, damping work, contact work, wall-spring work (friction etc.)
# A_FRACT: work done on the cohesive elements of softening bonds (contacts/softening.py)
A_PLATE, A_DAMP, A_CONTACT, A_WALLFRIC, A_MAXV2, A_EXT, A_FSUM, A_NSUM, A_FRACT = range(9)
NA = 9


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


@pnjit()
def run_steps(nsteps, dt, pos, vel, angv, rad, minv, iinv, ci, cj, ccls, cflag, fn, fs, ukn, uks, P,
              chunk, plo, phi, fbuf, W, fsw, brk_t, brk_x, brk_y, brk_mode, A, fext, dn, ds, kap):
    """Advance ``nsteps`` explicit steps. Forces at x^n from v^(n-1/2); then v^(n+1/2), x^(n+1).

    ``dn, ds, kap``: per-contact state of softening bonds (cohesive opening, slip, damage κ; zero otherwise)."""
    nch = chunk.size - 1
    N = pos.shape[0]
    wfk = np.zeros(nch)  # cohesive work per chunk (a second scalar reduction broke numba's parfor analysis)
    for _ in range(nsteps):
        t = W[W_TIME]
        wsum = 0.0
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
                if fl == 1:
                    fn1, ukn1 = law_step(fn0, ukn[c], dun, P[q, 0], P[q, 1], P[q, 2], P[q, 3], P[q, 4])
                    fs1, uks1 = law_step(fs0, uks[c], dus, P[q, 5], P[q, 6], P[q, 7], P[q, 8], P[q, 9])
                    mode = 0
                    wk = 0.0
                    if P[q, 15] != 0.0 and (kap[c] > 0.0 or -fn1 > P[q, 13] or abs(fs1) > P[q, 14] or (
                            P[q, 18] < 1e200 and (max(-fn1, 0.0) / P[q, 13]) ** P[q, 18]
                            + (abs(fs1) / P[q, 14]) ** P[q, 18] > 1.0)):
                        # softening bond, damaged or at its onset: cohesive element in series with the law
                        # (an intact one inside its onset surface keeps the law's forces: no call)
                        fs_tr = fs1
                        fn1, fs1, dn1, ds1, kap1, broken, smode, wk = soft_step(
                            fn0, fs0, fn1, fs1, dn[c], ds[c], kap[c], P[q, 0], P[q, 5], P[q, 13], P[q, 14],
                            P[q, 16], P[q, 17], P[q, 15], P[q, 18], P[q, 19])
                        # the law carries the series force: its Kelvin state from the corrected force
                        # (only where the element moved: an intact bond keeps the law's own update, so
                        # it stays bitwise the brittle bond)
                        if dn1 != dn[c]:
                            ukn1 = P[q, 3] * ukn[c] + P[q, 4] * (fn1 + fn0)
                        if ds1 != ds[c]:
                            uks1 = P[q, 8] * uks[c] + P[q, 9] * (fs1 + fs0)
                        dn[c] = dn1
                        ds[c] = ds1
                        kap[c] = kap1
                        if broken:
                            mode = smode
                            # friction takes over from the law's trial shear (capped below), as at a
                            # brittle break: G = G_min is then the brittle bond, also in compression
                            fs1 = fs_tr
                    elif -fn1 > P[q, 13]:
                        mode = 1  # tensile
                    elif abs(fs1) > P[q, 14]:
                        mode = 2  # shear
                    if mode > 0:
                        cflag[c] = 0
                        brk_t[c] = t
                        brk_mode[c] = mode
                        brk_x[c] = pos[i, 0] + nx * rad[i]
                        brk_y[c] = pos[i, 1] + ny * rad[i]
                        # the frictional contact takes over at the current geometry and force: its
                        # reference overlap ov0 (kept in ukn) makes the normal force continuous (a
                        # viscous bond has crept: k_el × geometric overlap would jump far above it)
                        ov = rad[i] + rad[j] - d
                        if fn1 > 0.0:
                            ukn1 = ov - fn1 / P[q, 10]
                        else:
                            fn1 = 0.0
                            ukn1 = ov
                        cap = P[q, 12] * fn1
                        if fs1 > cap:
                            fs1 = cap
                        elif fs1 < -cap:
                            fs1 = -cap
                        uks1 = 0.0
                    ukn[c] = ukn1
                    uks[c] = uks1
                    wf += wk
                else:
                    ov = rad[i] + rad[j] - d - ukn[c]  # ukn: reference overlap (0 for a new contact)
                    if ov <= 0.0:
                        fn1 = 0.0
                        fs1 = 0.0
                    else:
                        fn1 = P[q, 10] * ov
                        fs1 = fs0 + P[q, 11] * dus
                        cap = P[q, 12] * fn1
                        if fs1 > cap:
                            fs1 = cap
                        elif fs1 < -cap:
                            fs1 = -cap
                wc += 0.5 * (fn0 + fn1) * dun + 0.5 * (fs0 + fs1) * dus
                fn[c] = fn1
                fs[c] = fs1
                fx = -fn1 * nx + fs1 * tx  # force on i
                fy = -fn1 * ny + fs1 * ty
                fbuf[k, i, 0] += fx
                fbuf[k, i, 1] += fy
                fbuf[k, i, 2] += rad[i] * fs1
                fbuf[k, j, 0] -= fx
                fbuf[k, j, 1] -= fy
                fbuf[k, j, 2] += rad[j] * fs1
            wsum += wc
            wfk[k] = wf
        ytop = W[W_YTOP]
        ybot = W[W_YBOT]
        vtop = W[W_VTOP]
        vbot = W[W_VBOT]
        kw = W[W_KW]
        ksw = W[W_KSW]
        muw = W[W_MUW]
        alpha = W[W_DAMP]
        hasext = W[W_HASEXT] != 0.0
        ftop = 0.0
        fbot = 0.0
        wdamp = 0.0
        wplate = 0.0
        wfric = 0.0
        vmax2 = 0.0
        wext = 0.0
        for i in prange(N):
            fx = 0.0
            fy = 0.0
            tq = 0.0
            for k in range(nch):
                if i >= plo[k] and i <= phi[k]:
                    fx += fbuf[k, i, 0]
                    fy += fbuf[k, i, 1]
                    tq += fbuf[k, i, 2]
                    fbuf[k, i, 0] = 0.0
                    fbuf[k, i, 1] = 0.0
                    fbuf[k, i, 2] = 0.0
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
                ftop += f
                wplate += -f * vtop * dt
                s1, dw = _plate_shear(fsw[i, 0], (vel[i, 0] - angv[i] * r) * dt, ksw, muw * f)
                wfric += dw
                fsw[i, 0] = s1
                fx += s1
                tq -= r * s1
            elif fsw[i, 0] != 0.0:  # (no store where it is zero already: saves bandwidth)
                fsw[i, 0] = 0.0
            ov = ybot - (pos[i, 1] - r)
            if ov > 0.0:
                f = kw * ov
                fy += f
                fbot += f
                wplate += f * vbot * dt
                s1, dw = _plate_shear(fsw[i, 1], (vel[i, 0] + angv[i] * r) * dt, ksw, muw * f)
                wfric += dw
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
            wdamp += -(dfx * 0.5 * (vx + vx1) + dfy * 0.5 * (vy + vy1) + dtq * 0.5 * (om + om1)) * dt
            wext += (ex * vx1 + ey * vy1) * dt
            vel[i, 0] = vx1
            vel[i, 1] = vy1
            angv[i] = om1
            pos[i, 0] += vx1 * dt
            pos[i, 1] += vy1 * dt
            vmax2 = max(vmax2, vx1 * vx1 + vy1 * vy1)
        W[W_YTOP] = ytop + vtop * dt
        W[W_YBOT] = ybot + vbot * dt
        W[W_TIME] = t + dt
        W[W_FTOP] = ftop
        W[W_FBOT] = fbot
        A[A_PLATE] += wplate
        A[A_DAMP] += wdamp
        A[A_CONTACT] += wsum
        for k in range(nch):
            A[A_FRACT] += wfk[k]
        A[A_WALLFRIC] += wfric
        A[A_EXT] += wext
        A[A_FSUM] += 0.5 * (ftop + fbot)  # for the load averaged over a chunk of steps
        A[A_NSUM] += 1.0
        if vmax2 > A[A_MAXV2]:
            A[A_MAXV2] = vmax2
    return 0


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
