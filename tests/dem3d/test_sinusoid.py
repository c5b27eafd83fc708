"""The three sinusoid estimators of dem3d.sinusoid on signals with a planted amplitude ratio and phase."""
import numpy as np
import pytest

from dem3d.sinusoid import fit_sinusoid, peak_ratio, time_lag_phase

W = 2 * np.pi * 0.7
N = 160  # samples per cycle, about what the DSR runs use at 1 Hz
T = np.arange(3 * N) / N / 0.7


@pytest.mark.parametrize("phase_deg", [0.0, 4.1, 35.0, 66.6, 89.0])
def test_least_squares_fit_recovers_amplitude_and_phase_through_drift(phase_deg):
    # offset + linear + quadratic drift (a decaying start-up transient) are absorbed exactly
    y = 2.5 * np.sin(W * T + np.radians(phase_deg)) + 0.3 + 0.2 * T - 0.05 * T ** 2
    amp, ph = fit_sinusoid(T, y, W)
    assert amp == pytest.approx(2.5, rel=1e-10)
    assert np.degrees(ph) == pytest.approx(phase_deg, abs=1e-8)


@pytest.mark.parametrize("phase_deg", [-5.0, 0.0, 4.1, 35.0, 66.6, 89.0])
def test_peak_ratio_and_time_lag_on_a_steady_sinusoid(phase_deg):
    x = 1e-3 * np.sin(W * T)
    y = 2.5e-3 * np.sin(W * T + np.radians(phase_deg)) + 0.4
    # sampled peaks: the ratio is exact to the sampling of the crest, (ω dt)²/8 ≈ 2e-4
    assert peak_ratio(T, y, x, W) == pytest.approx(2.5, rel=3e-4)
    # the peak times are interpolated between samples: far better than one sample (2.25°)
    assert np.degrees(time_lag_phase(T, y, x, W)) == pytest.approx(phase_deg, abs=0.01)
