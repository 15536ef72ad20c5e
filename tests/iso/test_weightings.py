"""ISO 2631-1 weightings against the standards' tables, and the metrics against closed forms.

References (numbers transcribed below; sources in humps_sim/doc/iso2631.md):
- ISO 2631-1:1997 Table 3: Wk, Wd at the nominal one-third-octave centres
  0.5-80 Hz, Wf 0.02-4 Hz (factor x 1000, three figures as printed);
- ISO 8041-1:2017 Annex B (Tables B.3, B.5, B.8): design-goal factors at the
  exact centres 10^(n/10) Hz, four figures;
- ISO 8041-1:2017 Tables 4 and 5: tolerance regions and limits;
- ISO 8041 saw-tooth burst signals (100 rad/s, bursts at 1 s + 10 s k over
  60 s) and their r.m.s., VDV and MTVV (linear) indications.
"""

import math

import numpy as np
import pytest

from humps_sim.core import iso2631 as iso

NOMINAL = [0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0, 5.0, 6.3, 8.0, 10.0, 12.5,
           16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0]
# ISO 2631-1:1997 Table 3, factor x 1000.
TABLE3_WK = [418, 459, 477, 482, 484, 494, 531, 631, 804, 967, 1039, 1054, 1036, 988, 902,
             768, 636, 513, 405, 314, 246, 186, 132]
# Wd at 10 Hz: ISO 2631-1 prints 212; its own formulae and ISO 8041-1 Annex B give 202
# (0.2017). Kept as printed: within tolerance either way.
TABLE3_WD = [853, 944, 992, 1011, 1008, 968, 890, 776, 642, 512, 409, 323, 253, 212, 161,
             125, 100, 80.0, 63.2, 49.4, 38.8, 29.5, 21.1]
NOMINAL_WF = [0.02, 0.025, 0.0315, 0.04, 0.05, 0.063, 0.08, 0.1, 0.125, 0.16, 0.2, 0.25, 0.315,
              0.4, 0.5, 0.63, 0.8, 1.0, 1.25, 1.6, 2.0, 2.5, 3.15, 4.0]
TABLE3_WF = [24.2, 37.7, 59.7, 97.1, 157, 267, 461, 695, 895, 1006, 992, 854, 619, 384, 224,
             116, 53.0, 23.5, 9.98, 3.77, 1.55, 0.64, 0.25, 0.097]
# ISO 8041-1:2017 Annex B design goals at f = 10^(n/10) Hz.
ANNEX_B = {
    "Wk": {-3: 0.4188, 0: 0.4825, 3: 0.5308, 5: 0.8071, 8: 1.054, 10: 0.9884, 12: 0.7743,
           15: 0.4031, 18: 0.1857, 19: 0.1339, 20: 0.08873},
    "Wd": {-3: 0.854, 0: 1.011, 3: 0.8913, 5: 0.6398, 8: 0.3226, 10: 0.2017, 12: 0.1266,
           15: 0.06299, 18: 0.02946, 19: 0.0213, 20: 0.01414},
    "Wf": {-12: 0.2675, -10: 0.6951, -8: 1.004, -7: 0.9928, -5: 0.6149, -3: 0.2225,
           0: 0.02352, 3: 0.001566},
}


def tolerance(spec, f):
    """ISO 8041-1 Table 5 limits (upper, lower) as fractions, by Table 4's regions."""
    ft1, ft2, ft3, ft4 = spec.tolerance_transitions_hz
    if ft2 <= f <= ft3:
        return 0.12, 0.11
    if ft1 < f < ft4:
        return 0.26, 0.21
    return 0.26, 1.0


@pytest.mark.parametrize("rate", [50.0, 200.0, 1000.0, 2000.0])
@pytest.mark.parametrize("name,freqs,table", [("Wk", NOMINAL, TABLE3_WK),
                                              ("Wd", NOMINAL, TABLE3_WD),
                                              ("Wf", NOMINAL_WF, TABLE3_WF)])
def test_digital_weighting_within_iso8041_tolerance_of_table3(name, freqs, table, rate):
    digital = iso.design(name, rate)
    spec = digital.spec
    checked = 0
    for f, printed in zip(freqs, table):
        if f > iso.BAND_EDGE_FRACTION * rate:
            continue   # the data cannot carry it: the metrics say so (band_hz)
        got = abs(digital.response(f))
        want = printed / 1000.0
        upper, lower = tolerance(spec, f)
        assert want * (1 - lower) <= got <= want * (1 + upper), (name, rate, f, got, want)
        checked += 1
    assert checked >= (10 if name != "Wf" else 20)


@pytest.mark.parametrize("name", ["Wk", "Wd", "Wf"])
def test_analogue_definition_reproduces_annex_b_to_its_print(name):
    # Four significant figures: 0.05 % rounding; 0.1 % catches a wrong corner or Q
    # (Q4 = 0.63 -> 0.64 moves Wk at 12.5 Hz by 1.6 %).
    for n, printed in ANNEX_B[name].items():
        f = 10.0 ** (n / 10.0)
        got = abs(iso.analogue_response(name, f))
        assert got == pytest.approx(printed, rel=1e-3), (name, f)


@pytest.mark.parametrize("rate", [50.0, 100.0, 200.0, 400.0, 1000.0, 2000.0])
@pytest.mark.parametrize("name", ["Wk", "Wd"])
def test_discretisation_within_two_percent_of_the_analogue_curve(name, rate):
    # The documented accuracy (doc/iso2631.md): <= 1.42 % measured, at 80 Hz at 200
    # and 1000 Hz; the plain bilinear transform at 200 Hz would be 51 % low there.
    digital = iso.design(name, rate)
    f = np.array([x for x in NOMINAL if x <= digital.band_hz[1]])
    ratio = np.abs(digital.response(f)) / np.abs(iso.analogue_response(name, f))
    assert np.max(np.abs(ratio - 1.0)) < 0.02


@pytest.mark.parametrize("rate,f", [(50.0, 2.0), (50.0, 8.0), (50.0, 20.0), (200.0, 6.3),
                                    (200.0, 50.0), (1000.0, 1.0), (1000.0, 80.0),
                                    (2000.0, 12.5)])
def test_sine_gives_weighted_rms_of_w_times_amplitude_over_root_two(rate, f):
    amplitude = 0.7
    seconds = 60.0
    t = np.arange(int(seconds * rate)) / rate
    y = iso.weight(amplitude * np.sin(2 * np.pi * f * t), rate, "Wk")
    settled = y[int(20 * rate):]           # the 0.4 Hz high-pass's start transient is gone
    rms = math.sqrt(np.mean(settled ** 2))
    digital = abs(iso.design("Wk", rate).response(f))
    # Against the filter's own response: only the finite average is left (< 1e-4).
    assert rms == pytest.approx(digital * amplitude / math.sqrt(2), rel=1e-3)
    # Against the analogue curve: the discretisation, <= 2 %.
    analogue = abs(iso.analogue_response("Wk", f))
    assert rms == pytest.approx(analogue * amplitude / math.sqrt(2), rel=0.02)


@pytest.mark.parametrize("rate,f", [(1000.0, 4.0), (2000.0, 8.0), (1000.0, 1.0)])
def test_crest_factor_of_a_sine_is_root_two(rate, f):
    t = np.arange(int(40 * rate)) / rate
    y = iso.weight(np.sin(2 * np.pi * f * t), rate, "Wk")[int(20 * rate):]
    stats = iso.SignalStats(rate)
    stats.add(y)
    # A sampled peak is at most half a sample from the true one: >= sqrt(2) cos(pi f / fs).
    assert math.sqrt(2) * math.cos(math.pi * f / rate) - 1e-6 <= stats.crest_factor
    assert stats.crest_factor <= math.sqrt(2) * (1 + 1e-4)


@pytest.mark.parametrize("rate,f,seconds", [(1000.0, 5.0, 20.0), (200.0, 2.0, 30.0),
                                            (50.0, 8.0, 40.0)])
def test_vdv_and_mtvv_of_a_sine_match_their_closed_forms(rate, f, seconds):
    # VDV = (integral a^4 dt)^1/4 of B sin: B (3 T / 8)^(1/4); the sum of sin^4 over whole
    # periods with > 4 samples each is exactly 3 N / 8, so only the settling remains.
    amplitude = 0.9
    n_settle = int(20 * rate)
    n = int(seconds * rate)
    # One extra second after the measured part: at 50 Hz the interpolator's look-ahead
    # holds the last value over the record's final 19 samples (an end effect of 0.04 %
    # on this MTVV, documented), which is not what this test is about.
    t = np.arange(n_settle + n + int(rate)) / rate
    y = iso.weight(amplitude * np.sin(2 * np.pi * f * t), rate, "Wk")[n_settle:n_settle + n]
    stats = iso.SignalStats(rate)
    stats.add(y)
    b = abs(iso.design("Wk", rate).response(f)) * amplitude
    assert stats.vdv == pytest.approx(b * (3 * seconds / 8) ** 0.25, rel=1e-4)
    # MTVV: every 1 s window of an integer-Hz sine holds whole periods: max = r.m.s.
    assert stats.mtvv == pytest.approx(b / math.sqrt(2), rel=1e-4)
    running = iso.running_rms(y, rate)
    assert running.size == n - int(rate) + 1
    assert np.max(running) == pytest.approx(stats.mtvv, rel=1e-12)
    assert np.min(running) == pytest.approx(b / math.sqrt(2), rel=1e-4)
    assert stats.rms == pytest.approx(b / math.sqrt(2), rel=1e-4)


def sawtooth_bursts(cycles, rate):
    """ISO 8041's whole-body test signal: 1 m/s^2 saw-tooth at 100 rad/s, bursts at 1 + 10 k s."""
    period = 2 * np.pi / 100.0
    t = np.arange(int(60 * rate) + 1) / rate
    out = np.zeros_like(t)
    starts = [1.0] if cycles is None else [1.0 + 10.0 * k for k in range(6)]
    for t0 in starts:
        u = (t - t0) / period
        saw = 2.0 * (u - np.floor(0.5 + u))
        end = np.inf if cycles is None else t0 + cycles * period
        out += np.where((t >= t0) & (t <= end), saw, 0.0)
    return out


# (weighting, cycles per burst or None for continuous): (r.m.s., VDV, MTVV linear)
BURSTS = {
    ("Wk", 1): (0.0299, 0.323, 0.0944), ("Wk", 4): (0.0577, 0.455, 0.182),
    ("Wk", 16): (0.115, 0.648, 0.363), ("Wk", None): (0.362, 1.15, 0.364),
    ("Wd", 1): (0.00669, 0.0779, 0.0212), ("Wd", 4): (0.0116, 0.0923, 0.0366),
    ("Wd", 16): (0.0197, 0.115, 0.0611), ("Wd", None): (0.059, 0.197, 0.0611),
    ("band", 1): (0.0433, 0.498, 0.137), ("band", None): (0.546, 1.77, 0.547),
}


@pytest.mark.parametrize("rate", [1000.0, 2000.0])
@pytest.mark.parametrize("key", list(BURSTS), ids=lambda k: f"{k[0]}-{k[1] or 'cont'}")
def test_iso8041_sawtooth_bursts(key, rate):
    # The standard's tolerances: 10 % on r.m.s. and MTVV, 12 % on VDV (measured here: <= 2.1 %).
    name, cycles = key
    rms, vdv, mtvv = BURSTS[key]
    stats = iso.SignalStats(rate)
    stats.add(iso.weight(sawtooth_bursts(cycles, rate), rate, name))
    assert stats.rms == pytest.approx(rms, rel=0.10)
    assert stats.vdv == pytest.approx(vdv, rel=0.12)
    assert stats.mtvv == pytest.approx(mtvv, rel=0.10)


def test_low_rate_weighting_lines_up_with_a_high_rate_one():
    # The interpolation must not shift the weighted signal in time: 50 Hz data weighted
    # here equal the 1 kHz weighting of the same motion, sampled at the 50 Hz instants.
    rng = np.random.default_rng(3)
    freqs, phases = rng.uniform(0.7, 18.0, 15), rng.uniform(0, 2 * np.pi, 15)

    def motion(t):
        return sum(np.sin(2 * np.pi * f * t + p) for f, p in zip(freqs, phases))

    fast = iso.weight(motion(np.arange(30000) / 1000.0), 1000.0, "Wk")[::20]
    slow = iso.weight(motion(np.arange(1500) / 50.0), 50.0, "Wk")
    settled = slice(250, None)
    error = np.sqrt(np.mean((fast[settled] - slow[settled]) ** 2))
    # Discretisation of both (<= 2 % each) and the interpolator's ripple; a one-sample
    # (20 ms) shift would give ~70 % at 18 Hz.
    assert error < 0.03 * np.sqrt(np.mean(fast[settled] ** 2))


def test_chunking_does_not_change_the_numbers_and_an_offset_gives_nothing():
    rng = np.random.default_rng(1)
    x = 9.81 + rng.normal(size=4000)
    for rate in (50.0, 1000.0):
        whole = iso.weight(x, rate, "Wk")
        filt = iso.WeightingFilter(iso.design("Wk", rate))
        parts = [filt.process(c) for c in np.array_split(x, 37)] + [filt.flush()]
        assert np.array_equal(np.concatenate(parts), whole)
        # The filter starts in the steady state of its first sample: a constant
        # (gravity, a sensor bias) leaves no start transient.
        assert np.max(np.abs(iso.weight(np.full(500, 9.81), rate, "Wk"))) < 1e-12


@pytest.mark.parametrize("value,reaction", [
    (0.2, "not uncomfortable"), (0.315, "a little uncomfortable"),
    (0.55, "a little uncomfortable / fairly uncomfortable"),
    (0.7, "fairly uncomfortable"), (0.9, "fairly uncomfortable / uncomfortable"),
    (1.3, "uncomfortable / very uncomfortable"), (2.2, "very uncomfortable / extremely uncomfortable"),
    (3.0, "extremely uncomfortable")])
def test_comfort_reaction_quotes_annex_c_overlaps(value, reaction):
    assert iso.comfort_reaction(value) == reaction


def test_band_covered_and_warnings_say_what_50_hz_data_miss():
    assert iso.design("Wk", 50.0).band_hz == (0.5, 22.5)
    assert iso.design("Wk", 1000.0).band_hz == (0.5, 80.0)
    warnings = iso.band_warnings(50.0, 3.0)
    assert any("22.5 Hz of 80 Hz" in w and "lower bounds" in w for w in warnings)
    assert not any("Hz of 80 Hz" in w for w in iso.band_warnings(1000.0, 100.0))


def test_seat_metrics_vector_sum_and_weighting_labels():
    rate = 1000.0
    t = np.arange(int(30 * rate)) / rate
    x, y, z = 0.3 * np.sin(2 * np.pi * 1 * t), 0.2 * np.sin(2 * np.pi * 2 * t), np.sin(
        2 * np.pi * 5 * t)
    m = iso.seat_metrics(x, y, z, rate)
    assert m["av"] == pytest.approx(math.sqrt(m["awx_wd"] ** 2 + m["awy_wd"] ** 2
                                              + m["awz_wk"] ** 2), rel=1e-12)
    assert m["weightings"]["awz_wk"] == "Wk" and m["weightings"]["awx_wd"] == "Wd"
    assert m["weightings"]["rms_z"].startswith("none")
    only_z = iso.seat_metrics(None, None, z, rate)
    assert only_z["awx_wd"] is None and only_z["av"] == only_z["awz_wk"]
    with pytest.raises(iso.IsoError, match="NaN"):
        iso.seat_metrics(x, y, np.where(t > 1, np.nan, z), rate)
