"""The 3D DEM's hot kernels: the contact update (every linear viscoelastic law through the one
recurrence of :mod:`rheology.discrete`), the particle integration, and the cell list that finds the
bonds. Plain ``@njit`` functions over structure-of-arrays; the front end is :mod:`dem3d.engine`.

Arrays (float64 positions: a step's displacement is far below float32 resolution):

* particles ``pos``, ``vel``, ``omg`` (N, 3) m, m/s, rad/s; ``invm``, ``invI`` (N)
  1/kg, 1/(kg m²) — zero for kinematic (plate) particles and clump members;
* contacts ``ci``, ``cj`` (M) particle indices, ``lever`` (M) r_i/(r_i + r_j), ``ctype`` (M) row of
  the coefficient table;
  ``st`` (4·(1 + S), M) the contact state, one row per component: ``[Fn, Fsx, Fsy, Fsz]`` (N;
  tension +) then, for each internal state e < S, ``[un_e, usx_e, usy_e, usz_e]`` (structure of
  arrays: the contact loop reads and writes each component as a contiguous stream, which is what
  lets it vectorise across contacts);
* ``coef`` (T, 2, ROW): the :mod:`rheology.discrete` rows per contact type, direction 0 normal,
  1 shear (the three shear components share the row);
* ``buf`` (chunks, N, 6): force (3) and moment (3) per particle, one buffer per thread chunk
  (race-free accumulation, summed in :func:`integrate`).

Step n: forces from x⁽ⁿ⁾ and the velocities that moved the particles there (v⁽ⁿ⁻½⁾; the contact
displacement increment is v_rel·Δt at the contact point), then v⁽ⁿ⁺½⁾ = v⁽ⁿ⁻½⁾ + Δt·F/m,
x⁽ⁿ⁺¹⁾ = x⁽ⁿ⁾ + Δt·v⁽ⁿ⁺½⁾ (the PFC scheme). The shear state (force and every internal state) is
projected on the current tangent plane each step (small-strain tests: the rigid rotation of the
contact frame is of the order of the strain amplitude, 1e-3, and is not otherwise tracked).

The contact pass (what made it fast, bench/dem3d.py): each thread chunk of contacts goes in blocks
of at most :data:`BLOCK` consecutive contacts of one type, so a block's coefficients are loop
constants; the block's loop — gathers of the two spheres' data, the state update, the force and
moment factor into a small per-chunk buffer — vectorises across contacts (4 doubles per AVX2
register), because it has no scatter, no branch (coincident centres give a zero normal instead of
a skip) and only unsigned contact indices (a signed index's negative-index wraparound hides the
unit stride from LLVM); then a scalar loop adds the block's forces to the particles (the two-pass
reduction). Zero- and one-state rows are one loop each; more states are a few passes over the
block (kinematics, each state's term, each state's update, forces), each of which vectorises.

A law that is not linear in (F, uₑ, Δu) would be the one place a branch on the law id enters
:func:`contact_forces` (in the block dispatch); every linear law is a coefficient row.
"""
from __future__ import annotations

import math

import numba
import numpy as np
from numba import prange

from asphalt_dem.jit import INLINE, njit, pnjit
from rheology.discrete import PER_STATE

# OpenMP wait policy: asphalt_dem/jit.py (one for both DEMs).

#: contact state columns per internal state (normal + three shear components)
STATE_COLS = 4


#: contacts per block of the contact pass: a block's forces (6 × BLOCK float64, 12 kB) stay in L1
#: between the block's vectorised state update and its scatter into the particle buffer
BLOCK = 256
#: work rows per chunk of the many-state pass (:func:`_states_block`): n (3), dist, Δu_n, Δu_s (3),
#: the old force (normal, projected shear: 4) and F⁺ as it is summed (4)
WORK_ROWS = 16


@numba.njit(**INLINE)
def _kinematics(xi, yi, zi, xj, yj, zj, vix, viy, viz, vjx, vjy, vjz, oix, oiy, oiz, ojx, ojy, ojz,
                lev, dt):
    """Unit normal i→j, centre distance, and the contact point's normal and shear displacement
    increments from the two spheres' velocities (v + ω × arm). Scalars only. Coincident centres
    (which a bonded lattice cannot have) give a zero normal (and no force, :func:`_forces`)."""
    dx = xj - xi
    dy = yj - yi
    dz = zj - zi
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    inv = 1.0 / max(dist, 1e-300)  # (branch-free: coincident centres give n = 0)
    nx = dx * inv
    ny = dy * inv
    nz = dz * inv
    li = dist * lev
    lj = dist - li
    wx = ojx * lj + oix * li
    wy = ojy * lj + oiy * li
    wz = ojz * lj + oiz * li
    vrx = vjx - vix - wy * nz + wz * ny
    vry = vjy - viy - wz * nx + wx * nz
    vrz = vjz - viz - wx * ny + wy * nx
    vn = vrx * nx + vry * ny + vrz * nz
    return nx, ny, nz, dist, vn * dt, (vrx - vn * nx) * dt, (vry - vn * ny) * dt, (vrz - vn * nz) * dt


@numba.njit(**INLINE)
def _tangential(x, y, z, nx, ny, nz):
    """(x, y, z) projected on the plane normal to n (scalars only)."""
    p = x * nx + y * ny + z * nz
    return x - p * nx, y - p * ny, z - p * nz


@numba.njit(**INLINE)
def _spring_block(pos, vel, omg, lever, ci, cj, st, k0, k1, dt, coef, t, o, ch):
    """Contacts k0..k1−1, all of type ``t`` with zero-state rows (springs): the state update, and
    per contact the force on i (``o[0:3]`` of the block column) and dist·(n × F) (``o[3:6]``, the
    moments' common factor). A straight line whose coefficients are loop constants: the loop
    vectorises across contacts (each state component is one contiguous row of ``st``)."""
    an = coef[t, 0, 1]
    afn = coef[t, 0, 2]
    asd = coef[t, 1, 1]
    afs = coef[t, 1, 2]
    for kq in range(k0, k1):
        k = numba.uint64(kq)  # unsigned: no negative-index wraparound, so st[:, k] streams
        i = ci[k]
        j = cj[k]
        nx, ny, nz, dist, dun, dsx, dsy, dsz = _kinematics(
            pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2],
            vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1], vel[j, 2],
            omg[i, 0], omg[i, 1], omg[i, 2], omg[j, 0], omg[j, 1], omg[j, 2], lever[k], dt)
        fo = st[0, k]
        gx, gy, gz = _tangential(st[1, k], st[2, k], st[3, k], nx, ny, nz)
        f_n = an * dun + afn * fo
        f_x = asd * dsx + afs * gx
        f_y = asd * dsy + afs * gy
        f_z = asd * dsz + afs * gz
        Fx, Fy, Fz, Dx, Dy, Dz = _forces(f_n, f_x, f_y, f_z, nx, ny, nz, dist)
        st[0, k] = f_n
        st[1, k] = f_x
        st[2, k] = f_y
        st[3, k] = f_z
        q = kq - k0
        o[ch, 0 * BLOCK + q] = Fx
        o[ch, 1 * BLOCK + q] = Fy
        o[ch, 2 * BLOCK + q] = Fz
        o[ch, 3 * BLOCK + q] = Dx
        o[ch, 4 * BLOCK + q] = Dy
        o[ch, 5 * BLOCK + q] = Dz


@numba.njit(**INLINE)
def _one_state_block(pos, vel, omg, lever, ci, cj, st, k0, k1, dt, coef, t, o, ch):
    """As :func:`_spring_block` for one-state rows (Burgers, gk:1, spring+burgers)."""
    an = coef[t, 0, 1]
    afn = coef[t, 0, 2]
    asd = coef[t, 1, 1]
    afs = coef[t, 1, 2]
    a1n = coef[t, 0, 3]
    b1n = coef[t, 0, 4]
    g1n = coef[t, 0, 5]
    h1n = coef[t, 0, 6]
    a1s = coef[t, 1, 3]
    b1s = coef[t, 1, 4]
    g1s = coef[t, 1, 5]
    h1s = coef[t, 1, 6]
    for kq in range(k0, k1):
        k = numba.uint64(kq)  # unsigned: no negative-index wraparound, so st[:, k] streams
        i = ci[k]
        j = cj[k]
        nx, ny, nz, dist, dun, dsx, dsy, dsz = _kinematics(
            pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2],
            vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1], vel[j, 2],
            omg[i, 0], omg[i, 1], omg[i, 2], omg[j, 0], omg[j, 1], omg[j, 2], lever[k], dt)
        fo = st[0, k]
        gx, gy, gz = _tangential(st[1, k], st[2, k], st[3, k], nx, ny, nz)
        un = st[4, k]
        ux, uy, uz = _tangential(st[5, k], st[6, k], st[7, k], nx, ny, nz)
        # F⁺ = a_du·Δu + a_f·F + a₁·u₁, u₁⁺ = b₁·u₁ + g₁·(F⁺ + F) + h₁·Δu
        f_n = an * dun + afn * fo + a1n * un
        f_x = asd * dsx + afs * gx + a1s * ux
        f_y = asd * dsy + afs * gy + a1s * uy
        f_z = asd * dsz + afs * gz + a1s * uz
        st[4, k] = b1n * un + g1n * (f_n + fo) + h1n * dun
        st[5, k] = b1s * ux + g1s * (f_x + gx) + h1s * dsx
        st[6, k] = b1s * uy + g1s * (f_y + gy) + h1s * dsy
        st[7, k] = b1s * uz + g1s * (f_z + gz) + h1s * dsz
        Fx, Fy, Fz, Dx, Dy, Dz = _forces(f_n, f_x, f_y, f_z, nx, ny, nz, dist)
        st[0, k] = f_n
        st[1, k] = f_x
        st[2, k] = f_y
        st[3, k] = f_z
        q = kq - k0
        o[ch, 0 * BLOCK + q] = Fx
        o[ch, 1 * BLOCK + q] = Fy
        o[ch, 2 * BLOCK + q] = Fz
        o[ch, 3 * BLOCK + q] = Dx
        o[ch, 4 * BLOCK + q] = Dy
        o[ch, 5 * BLOCK + q] = Dz


@numba.njit(**INLINE)
def _states_block(pos, vel, omg, lever, ci, cj, st, k0, k1, dt, coef, t, o, ch, w):
    """As :func:`_spring_block` for rows of any state count, as a few passes over the block that
    each vectorise: the kinematics and the force's own terms (kept in the chunk's work rows ``w``,
    see :data:`WORK_ROWS`), then per state its projection and term of F⁺, then per state its
    update, then the forces. The same operations in the same order as one contact at a time::

        F⁺ = a_du·Δu + a_f·F + Σₑ aₑ·uₑ   (e in order; the shear states projected like the force)
        uₑ⁺ = bₑ·uₑ + gₑ·(F⁺ + F) + hₑ·Δu
    """
    ns = int(coef[t, 0, 0])
    an = coef[t, 0, 1]
    afn = coef[t, 0, 2]
    asd = coef[t, 1, 1]
    afs = coef[t, 1, 2]
    for kq in range(k0, k1):
        k = numba.uint64(kq)
        i = ci[k]
        j = cj[k]
        nx, ny, nz, dist, dun, dsx, dsy, dsz = _kinematics(
            pos[i, 0], pos[i, 1], pos[i, 2], pos[j, 0], pos[j, 1], pos[j, 2],
            vel[i, 0], vel[i, 1], vel[i, 2], vel[j, 0], vel[j, 1], vel[j, 2],
            omg[i, 0], omg[i, 1], omg[i, 2], omg[j, 0], omg[j, 1], omg[j, 2], lever[k], dt)
        fo = st[0, k]
        gx, gy, gz = _tangential(st[1, k], st[2, k], st[3, k], nx, ny, nz)
        q = kq - k0
        w[ch, 0 * BLOCK + q] = nx
        w[ch, 1 * BLOCK + q] = ny
        w[ch, 2 * BLOCK + q] = nz
        w[ch, 3 * BLOCK + q] = dist
        w[ch, 4 * BLOCK + q] = dun
        w[ch, 5 * BLOCK + q] = dsx
        w[ch, 6 * BLOCK + q] = dsy
        w[ch, 7 * BLOCK + q] = dsz
        w[ch, 8 * BLOCK + q] = fo
        w[ch, 9 * BLOCK + q] = gx
        w[ch, 10 * BLOCK + q] = gy
        w[ch, 11 * BLOCK + q] = gz
        w[ch, 12 * BLOCK + q] = an * dun + afn * fo
        w[ch, 13 * BLOCK + q] = asd * dsx + afs * gx
        w[ch, 14 * BLOCK + q] = asd * dsy + afs * gy
        w[ch, 15 * BLOCK + q] = asd * dsz + afs * gz
    for e in range(ns):
        c = STATE_COLS * (e + 1)
        r = 3 + PER_STATE * e
        a_n = coef[t, 0, r]
        a_s = coef[t, 1, r]
        for kq in range(k0, k1):
            k = numba.uint64(kq)
            q = kq - k0
            ux, uy, uz = _tangential(st[c + 1, k], st[c + 2, k], st[c + 3, k], w[ch, 0 * BLOCK + q],
                                     w[ch, 1 * BLOCK + q], w[ch, 2 * BLOCK + q])
            st[c + 1, k] = ux
            st[c + 2, k] = uy
            st[c + 3, k] = uz
            w[ch, 12 * BLOCK + q] += a_n * st[c, k]
            w[ch, 13 * BLOCK + q] += a_s * ux
            w[ch, 14 * BLOCK + q] += a_s * uy
            w[ch, 15 * BLOCK + q] += a_s * uz
    for e in range(ns):
        c = STATE_COLS * (e + 1)
        r = 3 + PER_STATE * e
        b_n = coef[t, 0, r + 1]
        g_n = coef[t, 0, r + 2]
        h_n = coef[t, 0, r + 3]
        b_s = coef[t, 1, r + 1]
        g_s = coef[t, 1, r + 2]
        h_s = coef[t, 1, r + 3]
        for kq in range(k0, k1):
            k = numba.uint64(kq)
            q = kq - k0
            st[c, k] = b_n * st[c, k] + g_n * (w[ch, 12 * BLOCK + q] + w[ch, 8 * BLOCK + q]) \
                + h_n * w[ch, 4 * BLOCK + q]
            st[c + 1, k] = b_s * st[c + 1, k] + g_s * (w[ch, 13 * BLOCK + q] + w[ch, 9 * BLOCK + q]) \
                + h_s * w[ch, 5 * BLOCK + q]
            st[c + 2, k] = b_s * st[c + 2, k] + g_s * (w[ch, 14 * BLOCK + q] + w[ch, 10 * BLOCK + q]) \
                + h_s * w[ch, 6 * BLOCK + q]
            st[c + 3, k] = b_s * st[c + 3, k] + g_s * (w[ch, 15 * BLOCK + q] + w[ch, 11 * BLOCK + q]) \
                + h_s * w[ch, 7 * BLOCK + q]
    for kq in range(k0, k1):
        k = numba.uint64(kq)
        q = kq - k0
        f_n = w[ch, 12 * BLOCK + q]
        f_x = w[ch, 13 * BLOCK + q]
        f_y = w[ch, 14 * BLOCK + q]
        f_z = w[ch, 15 * BLOCK + q]
        Fx, Fy, Fz, Dx, Dy, Dz = _forces(f_n, f_x, f_y, f_z, w[ch, 0 * BLOCK + q], w[ch, 1 * BLOCK + q],
                                         w[ch, 2 * BLOCK + q], w[ch, 3 * BLOCK + q])
        st[0, k] = f_n
        st[1, k] = f_x
        st[2, k] = f_y
        st[3, k] = f_z
        o[ch, 0 * BLOCK + q] = Fx
        o[ch, 1 * BLOCK + q] = Fy
        o[ch, 2 * BLOCK + q] = Fz
        o[ch, 3 * BLOCK + q] = Dx
        o[ch, 4 * BLOCK + q] = Dy
        o[ch, 5 * BLOCK + q] = Dz


@numba.njit(**INLINE)
def _forces(f_n, f_x, f_y, f_z, nx, ny, nz, dist):
    """A contact's force on i and dist·(n × F) (scalars only). Coincident centres (zero normal)
    transmit no force."""
    w = 1.0 if dist > 0.0 else 0.0
    # force on i (tension pulls i towards j); j gets the opposite
    Fx = w * (f_n * nx + f_x)
    Fy = w * (f_n * ny + f_y)
    Fz = w * (f_n * nz + f_z)
    # moments: arm_i = li·n on i, arm_j = −lj·n on j with force −F → lj·n × F; li + lj = dist
    return Fx, Fy, Fz, dist * (ny * Fz - nz * Fy), dist * (nz * Fx - nx * Fz), dist * (nx * Fy - ny * Fx)


@numba.njit(**INLINE)
def _scatter(ci, cj, lever, k0, k1, o, buf, ch):
    """Add block k0..k1's forces and moments to chunk ``ch``'s particle buffer."""
    for k in range(k0, k1):
        q = k - k0
        i = ci[k]
        j = cj[k]
        Fx = o[ch, 0 * BLOCK + q]
        Fy = o[ch, 1 * BLOCK + q]
        Fz = o[ch, 2 * BLOCK + q]
        mx = lever[k] * o[ch, 3 * BLOCK + q]
        my = lever[k] * o[ch, 4 * BLOCK + q]
        mz = lever[k] * o[ch, 5 * BLOCK + q]
        buf[ch, i, 0] += Fx
        buf[ch, i, 1] += Fy
        buf[ch, i, 2] += Fz
        buf[ch, i, 3] += mx
        buf[ch, i, 4] += my
        buf[ch, i, 5] += mz
        buf[ch, j, 0] -= Fx
        buf[ch, j, 1] -= Fy
        buf[ch, j, 2] -= Fz
        buf[ch, j, 3] += o[ch, 3 * BLOCK + q] - mx
        buf[ch, j, 4] += o[ch, 4 * BLOCK + q] - my
        buf[ch, j, 5] += o[ch, 5 * BLOCK + q] - mz


@pnjit()
def contact_forces(pos, vel, omg, lever, ci, cj, ctype, coef, st, dt, buf):
    """Update every contact's state and accumulate forces/moments into the per-chunk buffers.

    ``lever`` (M) = r_i/(r_i + r_j): the contact point's share of the centre distance on i's side;
    ``st`` (4·(1 + S), M): one row per state component (see the module notes). Each thread chunk
    of contacts goes in blocks of at most :data:`BLOCK` consecutive contacts of one type (a
    contact list sorted by type, as :class:`dem3d.engine.Model3D` keeps it, makes the blocks full):
    the block's state update, vectorised across its contacts, then its scatter into the chunk's
    buffer (a two-pass reduction: the vector pass writes no particle data)."""
    nchunk = buf.shape[0]
    m = ci.shape[0]
    # the blocks' forces, one row per chunk (allocated outside the parallel loop: an argument of
    # the loop's body, which numba marks non-aliasing, so the block loops need no overlap checks)
    o = np.empty((nchunk, 6 * BLOCK))
    w = np.empty((nchunk, WORK_ROWS * BLOCK))
    for ch in prange(nchunk):
        lo = (ch * m) // nchunk
        hi = ((ch + 1) * m) // nchunk
        k0 = lo
        while k0 < hi:
            t = ctype[k0]
            end = min(hi, k0 + BLOCK)
            k1 = k0 + 1
            while k1 < end and ctype[k1] == t:
                k1 += 1
            ns = int(coef[t, 0, 0])
            if ns == 0:
                _spring_block(pos, vel, omg, lever, ci, cj, st, k0, k1, dt, coef, t, o, ch)
            elif ns == 1:
                _one_state_block(pos, vel, omg, lever, ci, cj, st, k0, k1, dt, coef, t, o, ch)
            else:
                _states_block(pos, vel, omg, lever, ci, cj, st, k0, k1, dt, coef, t, o, ch, w)
            _scatter(ci, cj, lever, k0, k1, o, buf, ch)
            k0 = k1


@njit()
def integrate(pos, vel, omg, invm, invI, buf, dt):
    """Sum the chunk buffers, advance free particles, clear the buffers.

    Serial on purpose: it streams ~100 B per particle (about 5 ns each), less than what waking a
    second thread for one more parallel region costs per step (measured with bench/dem3d.py on a shared
    2-core machine); one parallel region per step (the contacts) is left."""
    n = pos.shape[0]
    nchunk = buf.shape[0]
    for i in range(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        mx = 0.0
        my = 0.0
        mz = 0.0
        for ch in range(nchunk):
            fx += buf[ch, i, 0]
            fy += buf[ch, i, 1]
            fz += buf[ch, i, 2]
            mx += buf[ch, i, 3]
            my += buf[ch, i, 4]
            mz += buf[ch, i, 5]
            for c6 in range(6):
                buf[ch, i, c6] = 0.0
        a = invm[i]
        if a > 0.0:
            b = invI[i]
            vx = vel[i, 0] + dt * fx * a
            vy = vel[i, 1] + dt * fy * a
            vz = vel[i, 2] + dt * fz * a
            vel[i, 0] = vx
            vel[i, 1] = vy
            vel[i, 2] = vz
            omg[i, 0] += dt * mx * b
            omg[i, 1] += dt * my * b
            omg[i, 2] += dt * mz * b
            pos[i, 0] += dt * vx
            pos[i, 1] += dt * vy
            pos[i, 2] += dt * vz


@njit()
def find_pairs(pos, rad, tol):
    """All pairs i<j with |xi−xj| < (ri+rj)(1+tol), by a cell list (cell = largest diameter)."""
    n = pos.shape[0]
    rmax = rad.max()
    h = 2.0 * rmax * (1.0 + tol)
    lo = np.empty(3)
    nc = np.empty(3, np.int64)
    for a in range(3):
        lo[a] = pos[:, a].min() - 1e-12
        nc[a] = max(1, int((pos[:, a].max() - lo[a]) / h) + 1)
    cell = np.empty(n, np.int64)
    for i in range(n):
        cx = int((pos[i, 0] - lo[0]) / h)
        cy = int((pos[i, 1] - lo[1]) / h)
        cz = int((pos[i, 2] - lo[2]) / h)
        cell[i] = (cz * nc[1] + cy) * nc[0] + cx
    order = np.argsort(cell)
    ncell = nc[0] * nc[1] * nc[2]
    start = np.full(ncell + 1, 0, np.int64)
    for i in range(n):
        start[cell[i] + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    out_i = []
    out_j = []
    for i in range(n):
        cx = int((pos[i, 0] - lo[0]) / h)
        cy = int((pos[i, 1] - lo[1]) / h)
        cz = int((pos[i, 2] - lo[2]) / h)
        for ddz in range(-1, 2):
            z = cz + ddz
            if z < 0 or z >= nc[2]:
                continue
            for ddy in range(-1, 2):
                y = cy + ddy
                if y < 0 or y >= nc[1]:
                    continue
                for ddx in range(-1, 2):
                    x = cx + ddx
                    if x < 0 or x >= nc[0]:
                        continue
                    c = (z * nc[1] + y) * nc[0] + x
                    for q in range(start[c], start[c + 1]):
                        j = order[q]
                        if j <= i:
                            continue
                        ddd = 0.0
                        for a in range(3):
                            ddd += (pos[j, a] - pos[i, a]) ** 2
                        lim = (rad[i] + rad[j]) * (1.0 + tol)
                        if ddd < lim * lim:
                            out_i.append(i)
                            out_j.append(j)
    return np.array(out_i, np.int64), np.array(out_j, np.int64)
