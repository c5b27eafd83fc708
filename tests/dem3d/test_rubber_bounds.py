"""Crumb rubber lowers the mastic's low-frequency phase angle: held against network bounds, not against
a number an earlier run gave.

The theorem (rheology/bounds.py, top of the complex section). At one frequency every contact of the
rubber-modified specimen is a complex spring built from two kinds of element: "bitumen" elements
αⱼ·G*_b(ω) (the Burgers contact is the binder's G* times a length) and "rubber" elements βⱼ·G_r (real);
a bitumen–rubber contact (Lin et al.'s Eq. 6.3) is one of each in series, rubber–rubber contacts are
rubber elements. Then, masses neglected:

1. **Tellegen**: K*·|Θ|² = Σ kⱼ·|uⱼ|² — the specimen's phase lies between the smallest and largest
   phase of its contact laws (here 0° … δ_bitumen): rubber can never raise δ. Rigorous and weak.
2. **Stieltjes / Bergman–Milton**: h(z) = K(z·x0)/K(x0), z = G*_b(ω)/x0 for a real reference binder
   modulus x0, is a mixture ∫dp(s)/(s/z + 1 − s) of series combinations whose mean ∫s dp equals
   f = d ln K/d ln x at x0. f is a property of the ELASTIC network: measured by elastic runs of the
   same specimen at x0(1 ± ε), bracketed by concavity (an elastic network's stiffness is concave in
   each element stiffness, so the two secant slopes bracket the tangent). The viscoelastic run's phase
   must lie in the phase interval of that lens: this holds the time-stepped Burgers contacts, the
   sinusoid fit and the rubber law table against the elastic network, two different computations.

The lens is checked first on tiny networks solved exactly, where it must hold for every network and
frequency, and must be narrow enough to bite.
"""
import numpy as np
import pytest

from dem3d import dsr
from dem3d.contacts.linear import Linear
from dem3d.virtual_dsr import VirtualDSR
from rheology.bounds import phase_cone, stieltjes_phase_bounds

P = {"Km_Pa": 2.0e7, "Cm_Pa_s": 4.0e7, "Kk_Pa": 1.0e6, "Ck_Pa_s": 5.0e6}
KW = dict(particle=0.5e-3, diameter=6e-3, calibrate=False)
F_HZ = 0.01


# --------------------------------------------------------------------------- exact tiny networks
def _network(rng, n=4):
    """A random n×n grid one-port: left column driven (U = 1), right column grounded; each edge is
    an x-element, a y-element, or one of each in series (an extra node). Returns a solver
    K(x, y) and the energy share of the x-elements at real (x, y)."""
    nodes = n * n
    edges = []  # (i, j, kind, coefficient)
    nxt = nodes
    for r in range(n):
        for c in range(n):
            i = r * n + c
            for j in ([i + 1] if c + 1 < n else []) + ([i + n] if r + 1 < n else []):
                kind = rng.choice(3, p=[0.4, 0.3, 0.3])
                if kind < 2:
                    edges.append((i, j, kind, rng.uniform(0.5, 2.0)))
                else:  # a bitumen–rubber contact: an x- and a y-element in series
                    edges.append((i, nxt, 0, rng.uniform(0.5, 2.0)))
                    edges.append((nxt, j, 1, rng.uniform(0.5, 2.0)))
                    nxt += 1
    N = nxt
    left = [r * n for r in range(n)]
    right = [r * n + n - 1 for r in range(n)]

    def solve(x, y):
        L = np.zeros((N, N), complex)
        g = np.array([a * (x if k == 0 else y) for _, _, k, a in edges])
        for (i, j, _, _), gj in zip(edges, g):
            L[i, i] += gj; L[j, j] += gj; L[i, j] -= gj; L[j, i] -= gj
        u = np.zeros(N, complex)
        u[left] = 1.0
        fixed = np.zeros(N, bool)
        fixed[left] = fixed[right] = True
        free = ~fixed
        u[free] = np.linalg.solve(L[np.ix_(free, free)], -L[np.ix_(free, fixed)] @ u[fixed])
        du = np.array([u[i] - u[j] for i, j, _, _ in edges])
        e = g * du * np.conj(du)
        K = e.sum()  # Tellegen: the driving-point stiffness at U = 1
        xs = np.array([k == 0 for _, _, k, _ in edges])
        return K, float((e[xs].sum() / K).real)

    return solve


def _burgers_z(f_hz, x0):
    w = 2 * np.pi * f_hz
    G = 1 / (1 / P["Km_Pa"] + 1 / (1j * w * P["Cm_Pa_s"]) + 1 / (P["Kk_Pa"] + 1j * w * P["Ck_Pa_s"]))
    return G / x0


def test_lens_holds_on_exact_networks_and_bites():
    """40 random grid networks × 4 binder frequencies, solved exactly: the phase of K(G*_b, G_r) lies in
    the lens of f computed exactly at the real reference (and f agrees with d ln K / d ln x); the lens is
    on average under 15 % of Tellegen's cone (measured 4.4 %; with f + 0.1 all 160 cases fall outside), and the series and parallel one-ports sit on its ends."""
    rng = np.random.default_rng(7)
    y = 1.5e6
    widths = []
    for _ in range(40):
        solve = _network(rng)
        for f_hz in (0.003, 0.01, 0.1, 1.0):
            x0 = abs(_burgers_z(f_hz, 1.0))
            K0, f = solve(x0, y)
            Kp, _ = solve(x0 * 1.001, y)
            Km, _ = solve(x0 / 1.001, y)
            assert f == pytest.approx(np.log(Kp.real / Km.real) / np.log(1.001 ** 2), abs=1e-5)
            z = _burgers_z(f_hz, x0)
            K, _ = solve(z * x0, y)
            lo, hi = stieltjes_phase_bounds(z, f)
            ph = np.degrees(np.angle(K))
            assert lo <= ph <= hi, (f_hz, f, lo, ph, hi)
            widths.append((hi - lo) / np.degrees(np.angle(z)))
    assert np.mean(widths) < 0.15, np.mean(widths)
    # two elements in series (s = f: the Reuss point) and in parallel (the Voigt point): the lens's ends
    z, a, b = _burgers_z(0.01, 1e6), 2.0, 3.0
    ser = 1 / (1 / (a * z) + 1 / b)
    lo, hi = stieltjes_phase_bounds(z, (1 / a) / (1 / a + 1 / b))  # f of the series pair at z = 1
    assert lo <= np.degrees(np.angle(ser)) <= hi
    par = a * z + b
    lo, hi = stieltjes_phase_bounds(z, a / (a + b))
    assert lo <= np.degrees(np.angle(par)) <= hi


# --------------------------------------------------------------------------- the virtual DSR
def _elastic_laws(test, laws, names, x0, w):
    """The specimen's law table with every bitumen element made elastic at binder modulus x0 (the same
    α·x0 split into normal and shear), rubber elements unchanged."""
    Gb = test.mastic.G_star(w)
    k = {n: [e[0].complex_stiffness(e[d], w) for d in (1, 2)] for n, e in zip(names, laws)}
    alpha = [kb / Gb for kb in k["bitumen-bitumen"]]
    kr = [complex(np.squeeze(v)).real for v in k["rubber-rubber"]]
    for d in range(2):  # the theorem's premise: real α; bitumen–rubber = bitumen and rubber elements in series
        assert abs(alpha[d].imag) < 1e-9 * abs(alpha[d])
        assert k["bitumen-rubber"][d] == pytest.approx(1 / (1 / k["bitumen-bitumen"][d] + 1 / kr[d]), rel=1e-9)
    kx = [a.real * x0 for a in alpha]
    table = {"bitumen-bitumen": kx, "bitumen-rubber": [1 / (1 / a + 1 / b) for a, b in zip(kx, kr)],
             "rubber-rubber": kr}
    return [(Linear, {"k": table[n][0]}, {"k": table[n][1]}) for n in names]


@pytest.fixture(scope="module")
def rubber():
    q = {**P, "rubber_volume_fraction": 0.3}
    base = dsr.sweep(P, [F_HZ], **KW)["points"][0]
    rub = dsr.sweep(q, [F_HZ], **KW)["points"][0]
    mastic = dsr.Mastic.from_params(q)
    spec = dsr.build_specimen(KW["diameter"], 2e-3, KW["particle"], mastic)
    test = VirtualDSR(spec, mastic, omega_ratio=0.2)  # dsr.sweep's ratio for the simple-cubic lattice
    from dem3d.mastic_laws import mastic_laws
    _, laws, names = mastic_laws(spec, mastic)
    w = 2 * np.pi * F_HZ
    Gb = mastic.G_star(w)
    x0 = abs(Gb)
    eps = 0.05
    # the same density scaling (modulus) for the three elastic runs: the same masses
    K = {e: test._run(w, x0, _elastic_laws(test, laws, names, x0 * (1 + e), w))["G"] for e in (-eps, 0.0, eps)}
    # concavity of K(x): secant slopes bracket the tangent, f = x0·K'(x0)/K(x0)
    f_lo = (K[eps] - K[0.0]) / eps / K[0.0]
    f_hi = (K[0.0] - K[-eps]) / eps / K[0.0]
    k_all = [e[0].complex_stiffness(e[d], w) for e in laws for d in (1, 2)]
    return dict(base=base, rub=rub, z=Gb / x0, f=(f_lo, f_hi), cone=phase_cone(k_all))


def test_rubber_phase_lies_in_tellegen_cone_and_stieltjes_lens(rubber):
    """Measured at 0.01 Hz, 30 % rubber: δ 18.39° (bitumen 35.34°); cone [0°, 35.46°]; elastic energy
    share of the bitumen elements f ∈ [0.510, 0.528] at x0 = |G*_b|; lens [17.63°, 19.18°] (a lens of
    f ± 0.1 misses every exact network of the test above; here f = 0.30 would give [10.2°, 11.0°])."""
    d = rubber["rub"]["phase_deg"]
    c_lo, c_hi = rubber["cone"]
    tol = 0.3  # the masses (a first torsional mode 5× above the drive) and the 3-cycle fit
    assert c_lo - tol <= d <= c_hi + tol, (d, rubber["cone"])
    f_lo, f_hi = rubber["f"]
    assert 0.0 < f_lo <= f_hi < 1.0 and f_hi - f_lo < 0.05, rubber["f"]  # concave, and a tight bracket
    lo, hi = stieltjes_phase_bounds(rubber["z"], (f_lo, f_hi))
    assert lo - tol <= d <= hi + tol, (d, lo, hi, rubber["f"])
    # the lens alone already says rubber lowers δ by more than 10°: its top is far below the bitumen's
    assert hi < rubber["base"]["phase_deg"] - 10.0, (hi, rubber["base"]["phase_deg"])


def test_rubber_phase_drop_regression(rubber):
    """REGRESSION check (a number an earlier run gave, not a bound): the drop 35.3° → 18.4° at 0.01 Hz,
    held to ±1°, so a change inside the lens is still seen."""
    assert rubber["base"]["phase_deg"] == pytest.approx(35.3, abs=1.0)
    assert rubber["rub"]["phase_deg"] == pytest.approx(18.4, abs=1.0)
