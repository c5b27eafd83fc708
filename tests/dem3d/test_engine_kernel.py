"""The blocked, vectorised contact kernel (``dem3d.kernels.contact_forces``) against a plain numpy
step written from the documented physics, contact by contact, with ``rheology.discrete.step`` for
the recurrence — not from the kernel's code. One step from a random state (perturbed lattice,
random velocities, spins and contact states) with four laws mixed (0, 1, 2 and 3 internal states),
contacts of all types interleaved (blocks of one contact) and sorted (blocks longer than the
kernel's BLOCK), one and two thread chunks; and a model given its contacts in another order runs
the same particles (the type sort and ``contact_order``).
"""
import numpy as np
import pytest

from dem3d.contacts import get_law
from dem3d.engine import Model3D
from dem3d.kernels import BLOCK, contact_forces
from dem3d.specimen import sc_prism
from rheology import discrete

B = {"Km": 2.0e4, "Cm": 4.0e4, "Kk": 1.0e3, "Ck": 5.0e3}
LAWS = [
    ("linear", {"k": 2.0e4}, {"k": 8.0e3}),
    ("burgers", B, {**B, "Km": 1.0e4}),
    ("burgers+network", {**B, "Ke": 4.0e2}, {**B, "Ke": 2.0e2}),
    ("gk", {"Km": 2.0e4, "Cm": 4.0e4, "K": [1.0e3, 5.0e3, 2.0e4], "C": [5.0e3, 2.0e3, 1.0e3]},
     {"Km": 1.5e4, "Cm": 3.0e4, "K": [2.0e3, 4.0e3, 1.0e4], "C": [3.0e3, 1.0e3, 2.0e3]}),
]


def _model(ctype_of, threads=1, seed=0):
    s = sc_prism(4e-3, 4e-3, 4e-3, 0.4e-3)  # 1331 spheres, 3630 bonds
    rng = np.random.default_rng(seed)
    rad = s.rad * rng.uniform(0.8, 1.2, s.n)  # unequal spheres: lever ≠ 1/2
    ctype = ctype_of(len(s.ci), rng)
    laws = [(get_law(n), pn, ps) for n, pn, ps in LAWS]
    m = Model3D(s.pos, rad, 1000.0, np.zeros(s.n, np.int64), s.ci, s.cj, ctype, laws, threads=threads)
    m.set_dt(0.3 * m.critical_dt())
    m.pos[:] += rng.normal(size=m.pos.shape) * 2e-5
    m.vel[:] = rng.normal(size=m.vel.shape) * 1e-3
    m.omg[:] = rng.normal(size=m.omg.shape) * 1.0
    m.st[:] = rng.normal(size=m.st.shape) * 1e-3
    return m


def _reference_step(m):
    """One contact step, contact by contact: new state (rows like ``m.st``) and the (N, 6) forces
    and moments on the particles."""
    st = m.st.copy()
    F = np.zeros((m.n_particles, 6))
    for k in range(m.n_contacts):
        i, j = m.ci[k], m.cj[k]
        d = m.pos[j] - m.pos[i]
        dist = np.linalg.norm(d)
        n = d / dist
        li = dist * m.rad[i] / (m.rad[i] + m.rad[j])
        lj = dist - li
        # relative velocity of the material points at the contact point (v + ω × arm)
        vr = (m.vel[j] + np.cross(m.omg[j], -lj * n)) - (m.vel[i] + np.cross(m.omg[i], li * n))
        du = vr * m.dt
        dun = du @ n
        dus = du - dun * n
        rows = m.coef[m.ctype[k]]
        S = int(rows[0, 0])
        f = st[0:4, k].copy()
        f[1:] -= (f[1:] @ n) * n  # the shear force in the current tangent plane
        u = st[4:4 + 4 * S, k].reshape(S, 4).copy()
        u[:, 1:] -= np.outer(u[:, 1:] @ n, n)  # and every shear state
        new_f = np.empty(4)
        new_u = np.empty((S, 4))
        new_f[0], new_u[:, 0] = discrete.step(rows[0], f[0], u[:, 0], dun)
        for c in range(1, 4):
            new_f[c], new_u[:, c] = discrete.step(rows[1], f[c], u[:, c], dus[c - 1])
        st[0:4, k] = new_f
        st[4:4 + 4 * S, k] = new_u.ravel()
        force_i = new_f[0] * n + new_f[1:]  # tension (+) pulls i towards j
        F[i, :3] += force_i
        F[j, :3] -= force_i
        F[i, 3:] += np.cross(li * n, force_i)
        F[j, 3:] += np.cross(-lj * n, -force_i)
    return st, F


def _interleaved(M, rng):
    return rng.integers(0, len(LAWS), M)


def _long_runs(M, rng):
    # two long runs (more than BLOCK contacts of one type) and a short one of each other type
    c = np.zeros(M, np.int64)
    c[: M // 2] = 1
    c[M // 2: M // 2 + 5] = 2
    c[M // 2 + 5: M // 2 + 9] = 3
    return c


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("ctype_of", [_interleaved, _long_runs])
def test_kernel_matches_a_contact_by_contact_reference(ctype_of, threads):
    m = _model(ctype_of, threads)
    assert m.n_contacts > 2 * BLOCK and np.all(np.diff(m.ctype) >= 0)  # the model sorts by type
    assert m.n_states == 3 and np.abs(m.st).min() > 0.0
    st_ref, F_ref = _reference_step(m)
    contact_forces(m.pos, m.vel, m.omg, m.lever, m.ci, m.cj, m.ctype, m.coef, m.st, m.dt, m.buf)
    F = m.buf.sum(axis=0)
    for r in range(m.st.shape[0]):
        np.testing.assert_allclose(m.st[r], st_ref[r], rtol=0, atol=1e-12 * np.abs(st_ref[r]).max())
    for c in range(6):
        np.testing.assert_allclose(F[:, c], F_ref[:, c], rtol=0, atol=1e-12 * np.abs(F_ref[:, c]).max())


def test_contact_order_does_not_change_the_run():
    """The same contacts given in another order: the model sorts them by type, ``contact_order``
    maps its contacts back to the given ones, and the particles move the same to roundoff (the
    force sums only add in another order)."""
    a = _model(_interleaved, seed=3)
    rng = np.random.default_rng(7)
    perm = rng.permutation(a.n_contacts)
    given_i, given_j, given_t = a.ci[perm], a.cj[perm], a.ctype[perm]
    b = Model3D(a.pos_ref, a.rad, 1000.0, a.group, given_i, given_j, given_t, a.laws, threads=1)
    b.set_density(a.mass / (4.0 / 3.0 * np.pi * a.rad ** 3))
    b.set_dt(a.dt)
    assert np.array_equal(b.ci, given_i[b.contact_order]) and np.array_equal(b.ctype, np.sort(given_t))
    for m in (a, b):
        m.reset_state()
        m.vel[:] = np.random.default_rng(1).normal(size=m.vel.shape) * 1e-3
    wave = np.zeros(201)
    a.run(wave, 1)
    b.run(wave, 1)
    scale = np.abs(a.pos - a.pos_ref).max()
    assert scale > 1e-8
    np.testing.assert_allclose(b.pos - b.pos_ref, a.pos - a.pos_ref, rtol=0, atol=1e-9 * scale)
    # contact k of b is given contact contact_order[k] = a's contact perm[contact_order[k]]
    k_in_a = perm[b.contact_order]
    np.testing.assert_allclose(b.fn, a.fn[k_in_a], rtol=0, atol=1e-9 * np.abs(a.fn).max())


def _has_avx2():
    try:
        import llvmlite.binding as ll

        return bool(ll.get_host_cpu_features().get("avx2", False))
    except Exception:  # pragma: no cover - feature query unavailable
        return False


@pytest.mark.skipif(not _has_avx2(), reason="the vector loops are checked where AVX2 (gathers) is available")
def test_the_block_loops_vectorise():
    """What made the kernel fast (bench/dem3d.py) is that LLVM vectorises the block loops across
    contacts; a small edit (a signed contact index, a branch in the loop, a scratch array allocated
    inside the parallel loop) silently undoes it. The compiled kernel must hold a packed square root
    for each of its three loops that compute the kinematics (zero-state, one-state, many-state),
    and packed gathers of the spheres' data."""
    import re

    import numba

    from asphalt_dem.jit import PARALLEL

    fresh = numba.njit(**{**PARALLEL, "cache": False})(contact_forces.py_func)  # cached code hides its asm
    m = _model(_interleaved)
    fresh(m.pos, m.vel, m.omg, m.lever, m.ci, m.cj, m.ctype, m.coef, m.st, m.dt, m.buf)
    asm = fresh.inspect_asm(fresh.signatures[0])
    assert len(re.findall(r"\bv?sqrtpd\b", asm)) >= 3
    assert len(re.findall(r"\bvgatherq?[dq]pd\b", asm)) >= 3 * 18
