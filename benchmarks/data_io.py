"""Data-layer figures: dataset file I/O at the paper's size, appends, the torch Dataset,
the serial line parser and the FileSource in a Lava graph.

    .venv/bin/python benchmarks/data_io.py

The paper's dataset: 1000 trials x 4 sensors x 6 s at 350 Hz (2100 samples), encoded to
1000 x 8 x 6000 spikes. Spikes here are random at the encoder's typical density (about 9 %
of steps, ~90 Hz) so the script does not depend on the encoder's speed.
"""

import os
import tempfile
import time

import numpy as np


def timed(fn, *a, **k):
    t = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t


def main():
    from lava_proprio.data import ProprioData, ProprioDataset, append_trial, read_dataset, write_data, write_dataset
    from lava_proprio.sensors.protocol import LineParser, format_line

    rng = np.random.default_rng(0)
    n, c, s, t = 1000, 4, 2100, 6000
    raw = (20 + np.cumsum(rng.standard_normal((n, c, s)), axis=2) / 6).astype(np.float32)
    labels = np.arange(n) % 10
    with tempfile.TemporaryDirectory() as tmp:
        p_raw = os.path.join(tmp, "raw.h5")
        _, t_write = timed(write_dataset, p_raw, raw, labels, 350.0, [f"object{i}" for i in range(10)])
        d, t_read = timed(read_dataset, p_raw)
        size_raw = os.path.getsize(p_raw)
        _, t_append = timed(append_trial, p_raw, raw[0], "object0")
        spikes = rng.random((n, 2 * c, t)) < 0.09
        enc = ProprioData(raw=raw, labels=labels, sample_rate_hz=350.0, label_names=d.label_names,
                          channel_names=d.channel_names, calibration=d.calibration, lengths=np.full(n, s),
                          spikes=spikes, spike_lengths=np.full(n, t), encoder={"seed": 0})
        p_enc = os.path.join(tmp, "enc.h5")
        _, t_write_s = timed(write_data, p_enc, enc)
        _, t_read_s = timed(read_dataset, p_enc)
        size_enc = os.path.getsize(p_enc)
        ds = ProprioDataset(p_enc, kind="spikes")
        _, t_items = timed(lambda: [ds[i] for i in range(200)])
        print(f"dataset 1000 x 4 x 2100 float32 readings ({raw.nbytes / 1e6:.1f} MB in memory):")
        print(f"  write_dataset {t_write:.2f} s, read_dataset {t_read:.2f} s, file {size_raw / 1e6:.1f} MB")
        print(f"  append_trial to the 1000-trial file: {t_append:.3f} s")
        print(f"with spikes 1000 x 8 x 6000 ({spikes.nbytes / 1e6:.0f} MB as bool, "
              f"{spikes.nbytes / 8e6:.0f} MB bit-packed):")
        print(f"  write {t_write_s:.2f} s, read {t_read_s:.2f} s, file {size_enc / 1e6:.1f} MB")
        print(f"  ProprioDataset(kind='spikes'): {200 / t_items:.0f} trials/s from one process")

    lines = b"".join(format_line(int(k * 1e6 / 350), rng.uniform(10, 40, 4)) for k in range(50_000))
    parser = LineParser(4)
    out, t_parse = timed(parser.feed, lines)
    assert len(out) == 50_000
    print(f"LineParser: {50_000 / t_parse:.0f} lines/s, {50_000 / t_parse / 350:.0f}x the board's 350 Hz")

    from lava.magma.core.run_conditions import RunSteps
    from lava_proprio.run_config import SimConfig
    from lava.proc.io.sink import RingBuffer as Sink
    from lava.proc.io.source import RingBuffer as Source

    from lava_proprio.sensors import FileSource

    steps = 4000
    with tempfile.TemporaryDirectory() as tmp:
        p = os.path.join(tmp, "play.h5")
        write_dataset(p, raw[:2], [0, 1], 350.0, ["a", "b"])
        cfg = SimConfig(select_tag="floating_pt")
        base_src = Source(data=raw[0, :, :steps].astype(float))
        base_sink = Sink(shape=(c,), buffer=steps)
        base_src.s_out.connect(base_sink.a_in)
        try:
            base_src.run(condition=RunSteps(num_steps=10), run_cfg=cfg)  # start-up excluded
            _, t_base = timed(base_src.run, condition=RunSteps(num_steps=steps), run_cfg=cfg)
        finally:
            base_src.stop()
        src = FileSource(p, pause_ms=100, loop=True)
        sink = Sink(shape=(c,), buffer=steps)
        src.s_out.connect(sink.a_in)
        try:
            src.run(condition=RunSteps(num_steps=10), run_cfg=cfg)
            _, t_fs = timed(src.run, condition=RunSteps(num_steps=steps), run_cfg=cfg)
        finally:
            src.stop()
    print(f"Lava source -> sink, {steps} steps: lava RingBuffer {steps / t_base:.0f} steps/s, "
          f"FileSource {steps / t_fs:.0f} steps/s")
    print(f"filesource_vs_ringbuffer: {t_base / t_fs:.2f}")


if __name__ == "__main__":
    main()
