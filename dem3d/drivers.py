"""The 3D DEM's time loop: one driver for every run (top plate following a wave, or a rigid top plate
under an applied torque), and the plate kernels it calls (reaction, placement, spin).

The driver takes the model's arrays as a few tuples (see :func:`run_steps`) that
:class:`dem3d.engine.Model3D` packs; optional pieces (walls, body force, clumps) are each skipped by
one branch per step when absent (empty arrays, zero gravity), so a plain model keeps its cost.

numba's on-disk cache keys a function on its own file only: :func:`run_steps` keeps a stale copy of
the kernels it calls from kernels.py, walls.py and clumps.py after those files change (a stale copy
of the contact kernel from before the state became one row per component, (4·(1 + S), M), reads
the new array wrongly and can crash). Run with ``ASPHALT_DEM_NO_CACHE=1`` (or touch this file)
after editing them.
"""
from __future__ import annotations

import math

import numpy as np

from asphalt_dem.jit import njit

from .clumps import clump_step
from .kernels import contact_forces, integrate
from .walls import body_force, cylinder_forces, move_walls

#: drive modes: the top plate turns about z by ``wave`` (rad), moves along z by ``wave`` (m), or is
#: a rigid body turning under an applied torque (stress control, MSCR)
ROTATE, AXIAL, TORQUE = 0, 1, 2


@njit()
def reaction(pos, buf, idx, mode):
    """Load on a plate from the specimen: torque about the z axis (mode 0) or z force (mode 1)."""
    s = 0.0
    for q in range(idx.shape[0]):
        i = idx[q]
        for ch in range(buf.shape[0]):
            if mode == 0:
                s += pos[i, 0] * buf[ch, i, 1] - pos[i, 1] * buf[ch, i, 0] + buf[ch, i, 5]
            else:
                s += buf[ch, i, 2]
    return s


@njit()
def place_plate(pos, vel, omg, pos0, idx, mode, value, dt):
    """Move the driven plate's particles to rotation angle / z offset ``value``; v = Δx/Δt."""
    c = math.cos(value)
    s = math.sin(value)
    for q in range(idx.shape[0]):
        i = idx[q]
        if mode == 0:
            x = c * pos0[q, 0] - s * pos0[q, 1]
            y = s * pos0[q, 0] + c * pos0[q, 1]
            z = pos0[q, 2]
        else:
            x = pos0[q, 0]
            y = pos0[q, 1]
            z = pos0[q, 2] + value
        vel[i, 0] = (x - pos[i, 0]) / dt
        vel[i, 1] = (y - pos[i, 1]) / dt
        vel[i, 2] = (z - pos[i, 2]) / dt
        pos[i, 0] = x
        pos[i, 1] = y
        pos[i, 2] = z


@njit()
def set_plate_spin(omg, idx, mode, rate):
    """The driven plate's particles spin with the plate (``rate`` about z in mode 0, none in mode 1)."""
    for q in range(idx.shape[0]):
        i = idx[q]
        omg[i, 0] = 0.0
        omg[i, 1] = 0.0
        omg[i, 2] = rate if mode == 0 else 0.0


@njit()
def run_steps(parts, cont, walls, body, clumps, drive, dt, nsteps, rec_a, rec_b):
    """Run ``nsteps`` steps. Tuples (all arrays but the drive's scalars):

    * ``parts`` = (pos, vel, omg, rad, invm, invI, buf); ``cont`` = (ci, cj, lever, ctype, coef, st),
      ``st`` one row per state component (:mod:`dem3d.kernels`);
    * ``walls`` = (wpar, wfs, rec_wall): cylindrical walls, moved by their velocities after each
      step, ``rec_wall[s, w]`` = force and torque on wall w at step s; ``body`` = (grav, bodym): a
      body force (acceleration, the mass it acts on, 0 for plates); ``clumps`` = (cl_start, cl_mem,
      cl_body, cl_invM, cl_I, cl_X, cl_V, cl_Q, cl_L) (:func:`dem3d.clumps.clump_step`);
    * ``drive`` = (mode, top_idx, top_pos0, bot_idx, wave, torque, I_plate, state).

    Modes :data:`ROTATE` / :data:`AXIAL`: the top plate follows ``wave`` (its value at step s is
    ``wave[s]``, s = 0..nsteps); ``rec_a``, ``rec_b`` = the loads on the top and bottom plates at every
    step's positions. Mode :data:`TORQUE`: the top plate is a rigid body (moment of inertia
    ``I_plate``) turning about z under ``torque[s]`` and the specimen's reaction (leapfrog, like the
    particles), ``state`` = [θ, θ̇] in/out; ``rec_a`` = θ and ``rec_b`` = the specimen's torque on
    the plate at every step.
    """
    pos, vel, omg, rad, invm, invI, buf = parts
    ci, cj, lever, ctype, coef, st = cont
    wpar, wfs, rec_wall = walls
    grav, bodym = body
    cl_start, cl_mem, cl_body, cl_invM, cl_I, cl_X, cl_V, cl_Q, cl_L = clumps
    mode, top_idx, top_pos0, bot_idx, wave, torque, I_plate, state = drive
    nw = wpar.shape[0]
    wrec = np.zeros((nw, 6))
    th = state[0]
    thd = state[1]
    pmode = 0 if mode == TORQUE else mode
    for s in range(nsteps):
        contact_forces(pos, vel, omg, lever, ci, cj, ctype, coef, st, dt, buf)
        if nw > 0:
            cylinder_forces(pos, vel, omg, rad, wpar, wfs, dt, buf, wrec)
            for w in range(nw):
                for c6 in range(6):
                    rec_wall[s, w, c6] = wrec[w, c6]
        body_force(buf, bodym, grav)
        load = reaction(pos, buf, top_idx, pmode)
        if mode == TORQUE:
            rec_a[s] = th
            rec_b[s] = load
        else:
            rec_a[s] = load
            rec_b[s] = reaction(pos, buf, bot_idx, pmode)
        if cl_invM.shape[0] > 0:
            clump_step(pos, vel, omg, buf, cl_start, cl_mem, cl_body, cl_invM, cl_I, cl_X, cl_V, cl_Q,
                       cl_L, dt)
        integrate(pos, vel, omg, invm, invI, buf, dt)
        move_walls(wpar, dt)
        if mode == TORQUE:
            thd += dt * (torque[s] + load) / I_plate
            old = th
            th = th + dt * thd
            new = th
        else:
            old = wave[s]
            new = wave[s + 1]
        place_plate(pos, vel, omg, top_pos0, top_idx, pmode, new, dt)
        set_plate_spin(omg, top_idx, pmode, (new - old) / dt)
    state[0] = th
    state[1] = thd
    return nsteps
