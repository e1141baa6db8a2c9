"""Population coding: N spindles per sensor (layout, drives, streams, Lava, information)."""

from pathlib import Path

import numpy as np
import pytest

# Lava fixes multiprocessing's start method when its runtime is first imported.
import lava.magma.runtime.message_infrastructure.multiprocessing  # noqa: F401,E402
from lava.magma.core.run_conditions import RunSteps
from lava_proprio.run_config import SimConfig
from lava.proc.io.sink import RingBuffer as Sink
from lava.proc.io.source import RingBuffer as Source

from lava_proprio.encoding import Population, SpindleEncoder, SpindleStream, encode, spindle_rates
from lava_proprio.encoding.conditioning import calibrate, resample
from lava_proprio.encoding.demo import grasp_profile

FS = 350.0
REFERENCE = Path(__file__).parent / "data" / "reference_n1.npz"


def _raw(n=2, seconds=0.5):
    return np.stack([grasp_profile(duration_s=seconds, fs=FS, seed=s) for s in range(n)])


def test_one_spindle_reproduces_the_stored_single_spindle_trials_bit_for_bit():
    # reference_n1.npz was written by the encoder before population coding existed
    ref = np.load(REFERENCE)
    steps = int(ref["steps"])
    expected = np.unpackbits(ref["spikes"], axis=-1)[..., :steps].astype(bool)
    kwargs = dict(seed=int(ref["seed"]), gamma_dynamic=ref["gamma_dynamic"],
                  gamma_static=float(ref["gamma_static"]))
    for extra in ({}, {"afferents_per_sensor": 1, "gamma_spread": 0.0}):
        spikes = encode(ref["raw"], float(ref["fs"]), trial_offset=int(ref["trial_offset"]), **kwargs, **extra)
        np.testing.assert_array_equal(spikes, expected)
    # the stream, trial by trial
    grid, _ = resample(ref["raw"], float(ref["fs"]))
    stream = SpindleStream(ref["calibration"], afferents_per_sensor=1, **kwargs)
    for k in range(grid.shape[0]):
        stream.reset(grid[k, :, 0], int(ref["trial_offset"]) + k)
        np.testing.assert_array_equal(stream.run(grid[k]), expected[k])
    assert expected.sum() > 1000


def test_layout_grid_of_drives_and_shared_fibres_match_single_spindles_exactly():
    raw = _raw(1)
    gd = np.array([40.0, 70.0, 100.0, 70.0])
    pop = Population(4, (30.0, 20.0))
    spike_gd, spike_gs = pop.spindle_drives(gd, np.full(4, 70.0))
    # the documented grid: (gd - s, gs - s), (gd + s, gs - s), (gd - s, gs + s), (gd + s, gs + s)
    np.testing.assert_array_equal(spike_gd[0], [10.0, 70.0, 10.0, 70.0])
    np.testing.assert_array_equal(spike_gs[0], [50.0, 50.0, 90.0, 90.0])
    assert pop.channel(2, 3, "II") == 2 * (2 * 4 + 3) + 1
    assert pop.channel_names(["a"])[:3] == ["a/s0/Ia", "a/s0/II", "a/s1/Ia"]

    spikes, stats = encode(raw, FS, seed=1, gamma_dynamic=gd, afferents_per_sensor=4,
                           gamma_spread=(30.0, 20.0), return_stats=True)
    assert spikes.shape == (1, 32, int(raw.shape[2] * 1000 / FS))
    # the population kernel (fibres shared between spindles) gives each spindle's rates
    # exactly as that spindle alone with its own drives
    grid, _ = resample(raw, FS)
    length, _ = calibrate(grid[0], stats.calibration[:, 0:1], stats.calibration[:, 1:2], (0.95, 1.08))
    stream = SpindleStream(stats.calibration, gd, 70.0, seed=1, afferents_per_sensor=4,
                           gamma_spread=(30.0, 20.0))
    stream.reset(grid[0, :, 0], 0)
    ia, ii = stream.rates(grid[0])
    ia_1, ii_1 = spindle_rates(np.repeat(length, 4, axis=0), gamma_dynamic=spike_gd.ravel(),
                               gamma_static=spike_gs.ravel())
    np.testing.assert_array_equal(ia, ia_1)
    np.testing.assert_array_equal(ii, ii_1)
    # more static drive -> more II; the spindles differ
    assert ii[2].mean() > ii[0].mean() + 5
    assert not np.array_equal(spikes[0, 0], spikes[0, 2])


def test_rank_zero_of_a_population_without_spread_is_the_single_spindle():
    raw = _raw(2)
    one = encode(raw, FS, seed=4)
    four = encode(raw, FS, seed=4, afferents_per_sensor=4)
    by = four.reshape(2, 4, 4, 2, -1)  # trials, sensors, spindles, afferents, steps
    np.testing.assert_array_equal(by[:, :, 0], one.reshape(2, 4, 2, -1))
    # the other spindles have their own Poisson streams: same rates, other spikes
    for j in range(1, 4):
        assert not np.array_equal(by[:, :, j], by[:, :, 0])
        assert abs(int(by[:, :, j].sum()) - int(by[:, :, 0].sum())) < 0.15 * by[:, :, 0].sum()


def test_stream_steps_equal_encode_for_a_population():
    raw = _raw(2)
    spikes, stats = encode(raw, FS, seed=9, afferents_per_sensor=3, gamma_spread=25.0,
                           trial_offset=5, return_stats=True)
    grid, _ = resample(raw, FS)
    stream = SpindleStream(stats.calibration, seed=9, afferents_per_sensor=3, gamma_spread=25.0)
    for k in range(2):
        stream.reset(grid[k, :, 0], 5 + k)
        out = np.stack([stream.step(grid[k, :, t]) for t in range(grid.shape[2])], axis=1)
        np.testing.assert_array_equal(out, spikes[k])


def test_lava_graph_with_four_spindles_per_sensor_equals_encode():
    raw = np.round(_raw(2, seconds=0.4))  # ADC counts: what a fixed_pt (int32) source carries
    gd = np.array([40.0, 70.0, 100.0, 140.0])
    spikes, stats = encode(raw, FS, seed=7, gamma_dynamic=gd, afferents_per_sensor=4, gamma_spread=30.0,
                           return_stats=True)
    grid, _ = resample(raw, FS)
    steps = grid.shape[2]
    played = [(-1, 3), (1, steps), (0, steps)]
    readings = np.concatenate([grid[k] if k >= 0 else np.full((4, n), 5.0) for k, n in played], axis=1)
    index = np.concatenate([np.full(n, float(k)) for k, n in played])[None]
    expected = np.concatenate([spikes[k] if k >= 0 else np.zeros((32, n), bool) for k, n in played], axis=1)
    total = readings.shape[1]
    source, trial_source = Source(data=readings), Source(data=index)
    encoder = SpindleEncoder(calibration=stats.calibration, gamma_dynamic=gd, seed=7,
                             afferents_per_sensor=4, gamma_spread=30.0)
    assert encoder.s_out.shape == (32,)
    sink = Sink(shape=(32,), buffer=total)
    source.s_out.connect(encoder.a_in)
    trial_source.s_out.connect(encoder.trial_in)
    encoder.s_out.connect(sink.a_in)
    try:
        sink.run(condition=RunSteps(num_steps=total), run_cfg=SimConfig(select_tag="fixed_pt"))
        out = sink.data.get().astype(bool)
    finally:
        sink.stop()
    np.testing.assert_array_equal(out, expected)
    assert expected.sum() > 500


@pytest.mark.parametrize("n", [0, -1, 1.5, True, "4"])
def test_bad_population_size_is_rejected_before_any_work(n):
    with pytest.raises(ValueError, match="afferents_per_sensor must be an int >= 1"):
        encode(_raw(1), FS, afferents_per_sensor=n)
    with pytest.raises(ValueError, match="afferents_per_sensor"):
        SpindleStream(np.tile([0.0, 1.0], (4, 1)), afferents_per_sensor=n)


def test_spread_that_makes_a_drive_negative_is_rejected_naming_the_sensor():
    raw = np.zeros((50, 4, 21_000), dtype=np.float32)  # 50 minutes of grasps: the check comes first
    raw[:, :, 1] = 1.0
    with pytest.raises(ValueError, match=r"gamma_dynamic of sensor 2 negative .*10 - 30"):
        encode(raw, FS, gamma_dynamic=[70.0, 70.0, 10.0, 70.0], afferents_per_sensor=4, gamma_spread=30.0)
    with pytest.raises(ValueError, match="gamma_static of sensor 0 negative"):
        encode(raw, FS, gamma_static=20.0, afferents_per_sensor=2, gamma_spread=(0.0, 25.0))
    with pytest.raises(ValueError, match="gamma_spread must be a finite number >= 0"):
        encode(raw, FS, afferents_per_sensor=2, gamma_spread=-1.0)
    with pytest.raises(ValueError, match="gamma_dynamic of sensor 0 negative"):
        SpindleEncoder(calibration=np.tile([0.0, 1.0], (4, 1)), gamma_dynamic=5.0, afferents_per_sensor=4,
                       gamma_spread=10.0)
    # a single spindle has no spread to apply: the drives are used as given
    Population(1, 100.0).drive_levels(np.zeros(4), np.zeros(4))
    # one drive spread: the N spindles take N levels of it
    gd, gs = Population(3, (0.0, 25.0)).spindle_drives(np.full(1, 70.0), np.full(1, 30.0))
    np.testing.assert_array_equal(gd, [[70.0, 70.0, 70.0]])
    np.testing.assert_array_equal(gs, [[5.0, 30.0, 55.0]])


def test_linear_readout_of_window_counts_gains_from_four_spindles_per_sensor():
    from sklearn.linear_model import LogisticRegression
    from sklearn.model_selection import cross_val_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    from lava_proprio.training.synthetic import grasp_raw

    samples = int(0.6 * FS)
    raw, labels = grasp_raw(50, 5, 4, samples, FS, seed=2)
    raw = np.clip(raw, 0.0, 1.0)
    cal = np.tile([0.0, 1.0], (4, 1))
    scores = {}
    for n in (1, 4):
        spikes = encode(raw, FS, calibration=cal, seed=2, afferents_per_sensor=n, gamma_spread=20.0)
        counts = spikes.reshape(len(labels), spikes.shape[1], -1, 100).sum(-1).reshape(len(labels), -1)
        clf = make_pipeline(StandardScaler(), LogisticRegression(C=0.1, max_iter=2000))
        scores[n] = cross_val_score(clf, counts, labels, cv=5).mean()
    # measured: 0.59 with one spindle per sensor, 0.70 with four
    assert scores[4] >= scores[1] + 0.05, scores


def test_population_raster_figure_follows_the_layout(tmp_path):
    from lava_proprio.encoding.demo import plot_population, plot_population_raster

    raw = grasp_profile(duration_s=0.3, fs=FS, seed=0)
    path = plot_population(raw, FS, tmp_path / "pop.png", afferents_per_sensor=2, gamma_spread=10.0)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="spikes have 8 channels, the layout of 4 sensors x 2 spindles has 16"):
        plot_population_raster(raw, np.zeros((8, 300), bool), FS, Population(2), tmp_path / "x.png")
