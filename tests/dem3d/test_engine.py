"""Engine checks: momentum conservation, thread-count independence, the cell list against brute
force, checkpoint/restore bit for bit."""
import numpy as np

from dem3d.contacts.burgers import Burgers
from dem3d.engine import Model3D, find_pairs
from dem3d.specimen import sc_prism

P = {"Km": 2.0e4, "Cm": 4.0e4, "Kk": 1.0e3, "Ck": 5.0e3}


def _free_lattice(threads, seed=0):
    s = sc_prism(2e-3, 2e-3, 2e-3, 0.4e-3)
    g = np.zeros(s.n, np.int64)  # all free (no plates): an isolated body
    from dem3d.specimen import _bonds

    ci, cj = _bonds(s.pos, s.rad, g)
    m = Model3D(s.pos, s.rad, 1000.0, g, ci, cj, np.zeros(len(ci), np.int64), [(Burgers, P, P)],
                threads=threads)
    rng = np.random.default_rng(seed)
    m.vel[:] = rng.normal(size=m.vel.shape) * 1e-4
    m.omg[:] = rng.normal(size=m.omg.shape) * 1e-1
    m.set_dt(0.5 * m.critical_dt())
    return m


def test_momentum_conserved_and_thread_independent():
    m1 = _free_lattice(1)
    m2 = _free_lattice(2)
    p0 = (m1.mass[:, None] * m1.vel).sum(axis=0)
    wave = np.zeros(301)
    m1.run(wave, 1)
    m2.run(wave, 1)
    p1 = (m1.mass[:, None] * m1.vel).sum(axis=0)
    scale = (m1.mass[:, None] * np.abs(m1.vel)).sum()
    assert np.all(np.abs(p1 - p0) < 1e-12 * scale)
    # summation order differs between chunkings only at roundoff
    assert np.allclose(m1.pos, m2.pos, rtol=0, atol=1e-15)
    assert np.allclose(m1.fn, m2.fn, rtol=1e-9, atol=1e-20)


def test_cell_list_matches_brute_force():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 1e-2, size=(400, 3))
    rad = rng.uniform(2e-4, 6e-4, size=400)
    ci, cj = find_pairs(pos, rad, 0.0)
    got = set(zip(ci.tolist(), cj.tolist()))
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    lim = rad[:, None] + rad[None]
    want = {(i, j) for i in range(400) for j in range(i + 1, 400) if d[i, j] < lim[i, j]}
    assert got == want


def test_checkpoint_restart_bit_for_bit():
    m = _free_lattice(1)
    wave = np.zeros(101)
    m.run(wave, 1)
    ck = {k: np.array(v, copy=True) for k, v in m.checkpoint().items()}
    m.run(wave, 1)
    a = m.pos.copy()
    m.restore(ck)
    m.run(wave, 1)
    assert np.array_equal(a, m.pos)


def test_state_grows_with_the_laws_and_matches_a_fresh_model():
    """A model built with linear contacts (no internal state) that is given gk:4 contacts widens its
    contact state and then runs exactly like a model built with gk:4 from the start."""
    from dem3d.contacts.gk import GeneralizedKelvin
    from dem3d.contacts.linear import Linear

    gk4 = {"Km": 2.0e4, "Cm": 4.0e4, "K": [1.0e3, 5.0e3, 2.0e4, 4.0e3], "C": [5.0e3, 2.0e3, 1.0e3, 3.0e3]}
    s = sc_prism(2e-3, 2e-3, 2e-3, 0.4e-3)
    ct = np.zeros(len(s.ci), np.int64)
    a = Model3D(s.pos, s.rad, 1000.0, s.group, s.ci, s.cj, ct, [(Linear, {"k": 1e4}, {"k": 1e4})])
    assert a.n_states == 0 and a.ukn.shape[1] == 0
    a.set_laws([(GeneralizedKelvin, gk4, gk4)])
    b = Model3D(s.pos, s.rad, 1000.0, s.group, s.ci, s.cj, ct, [(GeneralizedKelvin, gk4, gk4)])
    assert a.st.shape == b.st.shape == (4 * 5, len(s.ci))
    wave = 1e-6 * np.sin(np.linspace(0, 2 * np.pi, 201))
    for m in (a, b):
        m.set_dt(0.5 * m.critical_dt())
        top, _ = m.run(wave, 0)
    assert np.abs(b.ukn).max() > 0 and np.abs(b.uks[0]).max() > 0  # the Kelvin states are in use
    assert np.array_equal(a.st, b.st) and np.array_equal(a.pos, b.pos)
