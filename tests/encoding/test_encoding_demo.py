"""The encoder demo and the figures script write real PNGs of the encoding."""

import numpy as np
from matplotlib import image

from lava_proprio.encoding import encode
from lava_proprio.encoding.demo import grasp_profile, run_encoder_demo
from lava_proprio.encoding.figures import main as figures_main


def _looks_like_a_plot(path):
    img = image.imread(path)
    assert img.ndim == 3 and img.shape[0] > 300 and img.shape[1] > 500
    # not blank: many distinct colours (lines, raster, text)
    assert np.unique(img.reshape(-1, img.shape[2])[::7], axis=0).shape[0] > 50


def test_demo_writes_png(tmp_path):
    path = run_encoder_demo(tmp_path / "demo")
    assert path == tmp_path / "demo" / "encoder_demo.png"
    _looks_like_a_plot(path)
    assert not list((tmp_path / "demo").glob(".*tmp*"))   # written atomically


def test_grasp_profile_is_a_grasp():
    raw = grasp_profile(duration_s=4.0, fs=350.0, n_sensors=4, seed=1)
    assert raw.shape == (4, 1400)
    t = np.arange(1400) / 350.0
    for c in range(4):
        rest = raw[c, t < 0.3].mean()
        hold = raw[c, (t > 1.2) & (t < 2.8)].mean()
        assert hold > rest + 200                  # the fingers close and stretch the sensors
        assert abs(raw[c, t > 3.8].mean() - rest) < 20   # and open again
    spikes = encode(raw[None], 350.0)
    # Ia fires more during the closing (lengthening) than at rest
    ia = spikes[0, 0::2]
    assert ia[:, 500:800].mean() > 1.5 * ia[:, :300].mean()


def test_figures_script(tmp_path):
    assert figures_main([str(tmp_path)]) == 0
    for name in ("encoding_ramp_hold.png", "encoding_example.png"):
        _looks_like_a_plot(tmp_path / name)
