"""The board's C core (firmware/core/) against lava_proprio: parameters, rates, spikes, lines, rv32.

Built with Debian's gcc on the host and with gcc-riscv64-unknown-elf + picolibc for rv32,
run under qemu-riscv32 (user mode); see the ``firmware`` fixture in conftest.py.
"""

import numpy as np
import pytest

import firmware_tools as ft
from lava_proprio.encoding import SpindleParams, SpindleStream, calibration_from_data
from lava_proprio.encoding.conditioning import resample, resample_indices
from lava_proprio.encoding.demo import grasp_profile
from lava_proprio.encoding.params import FIBRE_COLUMNS, fibre_table
from lava_proprio.sensors.protocol import checksum, format_line, parse_line

FS = 350
#: The stated float32 bound: the device's rates stay within this fraction of the
#: trial's peak rate of the PC encoder's (float64) at every step of a grasp trial
#: (measured: about 3e-6, i.e. under 1e-3 pps at peaks of about 240 pps).
RATE_BOUND = 2e-5


def _trial(seed):
    raw = grasp_profile(duration_s=6.0, fs=float(FS), seed=seed)
    return raw, calibration_from_data(raw[None])


def _device(program, raw, cal, seed, trial, qemu=False):
    text = "encode\n" + ft.trial_text(raw, FS, cal, seed=seed, trial=trial)
    return ft.parse_encode(ft.run_vectors(program, text, qemu=qemu), raw.shape[0])


def _python(raw, cal, seed, trial):
    grid, steps = resample(raw[None], float(FS))
    stream = SpindleStream(cal, seed=seed, generator="device")
    stream.reset(raw[:, 0], trial=trial)
    ia, ii = stream.rates(grid[0])
    return ia, ii, stream


def _check_spikes(dev, ia, ii, stream):
    """Spikes of the device against the device generator given the rates.

    With the device's own float32 probabilities the decisions must be the
    device's bit for bit; with the PC's float64 rates they may differ only
    where the uniform fell between the two probabilities. Returns that count.
    """
    n_ch = ia.shape[0]
    u = stream.rng[0].random((ia.shape[1], 2 * n_ch)).T  # the draws, device order
    dt32 = np.float32(1e-3)
    p_dev = np.empty_like(u)
    p_dev[0::2] = dev["ia"] * dt32
    p_dev[1::2] = dev["ii"] * dt32
    np.testing.assert_array_equal(u < p_dev, dev["spikes"])
    p_pc = np.empty_like(u)
    p_pc[0::2] = ia * 1e-3
    p_pc[1::2] = ii * 1e-3
    differ = (u < p_pc) != dev["spikes"]
    between = (u >= np.minimum(p_pc, p_dev)) & (u < np.maximum(p_pc, p_dev))
    assert not np.any(differ & ~between)
    return int(differ.sum())


def test_parameters_are_the_python_defaults(firmware):
    out = ft.run_vectors(firmware["host"], "params\n")
    rows = {ln.split()[0]: [float(v) for v in ln.split()[1:]] for ln in out.splitlines()}
    np.testing.assert_array_equal(np.array([rows[c] for c in FIBRE_COLUMNS]).T, fibre_table(SpindleParams()))
    p = SpindleParams()
    assert rows["tau_bag1"] == [p.bag1.tau] and rows["tau_bag2"] == [p.bag2.tau]
    assert rows["occlusion"] == [p.occlusion] and rows["substeps"] == [p.substeps]
    assert rows["filter_tau"] == [p.filter_tau] and tuple(rows["length_range"]) == p.length_range


def test_rates_and_spikes_match_the_python_encoder_over_grasp_trials(firmware):
    straddles = 0
    draws = 0
    for trial in range(3):
        raw, cal = _trial(seed=trial)
        dev = _device(firmware["host"], raw, cal, seed=11, trial=trial)
        steps = raw.shape[1] * 1000 // FS
        # the 350 Hz schedule: step n holds sample floor(n * fs / 1000), as the PC resamples
        np.testing.assert_array_equal(dev["step"], np.arange(steps))
        np.testing.assert_array_equal(dev["sample"], resample_indices(steps, float(FS)))
        ia, ii, stream = _python(raw, cal, seed=11, trial=trial)
        for py, c in ((ia, dev["ia"]), (ii, dev["ii"])):
            err = np.abs(py - c.astype(np.float64))
            assert err.max() <= RATE_BOUND * py.max(), (trial, err.max(), py.max())
            assert py.max() > 50.0  # a real grasp: the bound is not met by silence
        straddles += _check_spikes(dev, ia, ii, stream)
        draws += dev["spikes"].size
        assert dev["spikes"].mean() > 0.01  # rates of tens of pps give spikes
    # probabilities differ by < RATE_BOUND * 240 pps * 1 ms ~ 5e-6: a handful of straddles at most
    assert straddles <= 1e-5 * draws


def test_a_different_seed_or_trial_changes_the_spikes_only(firmware):
    raw, cal = _trial(seed=5)
    a = _device(firmware["host"], raw, cal, seed=1, trial=0)
    b = _device(firmware["host"], raw, cal, seed=1, trial=1)
    np.testing.assert_array_equal(a["ia"], b["ia"])
    assert (a["spikes"] != b["spikes"]).mean() > 0.01


def test_rv32_build_under_qemu_gives_the_host_results(firmware):
    raw, cal = _trial(seed=3)
    raw = raw[:, :700]  # 2 s: QEMU runs the soft parts slowly enough
    host = _device(firmware["host"], raw, cal, seed=2, trial=4)
    rv = _device(firmware["rv32"], raw, cal, seed=2, trial=4, qemu=True)
    np.testing.assert_array_equal(rv["sample"], host["sample"])
    for name in ("ia", "ii"):
        # same IEEE float32 arithmetic; libm's expf/logf differ by an ulp between glibc and picolibc
        np.testing.assert_allclose(rv[name], host[name], rtol=1e-5, atol=1e-4)
    ia, ii, stream = _python(raw, cal, seed=2, trial=4)
    assert _check_spikes(rv, ia, ii, stream) <= 2


def test_bench_digest_is_the_same_on_host_and_rv32(firmware):
    host = ft.run_vectors(firmware["host"], "bench 300\n")
    rv = ft.run_vectors(firmware["rv32"], "bench 300\n", qemu=True)
    assert host.startswith("digest ") and host == rv


@pytest.mark.parametrize("program", ["host", "rv32"])
def test_lines_are_the_protocol_bytes(firmware, program):
    rng = np.random.default_rng(4)
    values = (rng.normal(0, 300, (20, 4)) + np.where(rng.random((20, 4)) < 0.2, 0.0, 0.0005)).astype(np.float32)
    stamps = rng.integers(0, 2 ** 32, 20)
    text = "lines\n" + "".join(f"LP {t} 4 " + " ".join(repr(float(v)) for v in row) + "\n"
                               for t, row in zip(stamps, values))
    masks = rng.integers(0, 256, 20)
    text += "".join(f"LS {t} 4 {m:x}\n" for t, m in zip(stamps, masks))
    out = ft.run_vectors(firmware[program], text, qemu=program == "rv32", raw=True)
    lines = out.split(b"\r\n")[:-1]
    assert len(lines) == 40
    for t, row, line in zip(stamps, values, lines[:20]):
        assert line + b"\r\n" == format_line(int(t), [float(v) for v in row])
        got_t, got = parse_line(line, 4)
        assert got_t == t and np.all(np.abs(got - row) <= 0.0005 + 1e-4 * np.abs(row))
    for t, m, line in zip(stamps, masks, lines[20:]):
        payload = line[1:line.index(b"*")]
        assert payload == b"LS,%d,%02X" % (t, m)
        assert int(line[-2:], 16) == checksum(payload)
