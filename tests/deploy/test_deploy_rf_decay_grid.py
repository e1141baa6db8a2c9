"""The RF-IZ decay round trip through netx, over every decay pair training can produce.

lava-dl's RF-IZ neuron keeps (sin_decay, cos_decay) inside the unit circle's first quadrant:
``clamp()`` limits the gain to p_scale - 1 = 4095 and clamps sin >= 1, cos >= 0; exported, they
are integers. So the whole grid is every integer pair with 1 <= sin, 0 <= cos and
sin**2 + cos**2 <= 4095**2: 13.2 million pairs. netx converts each pair to (period, decay) and
Lava's RF_IZ converts back with a truncating int32; the export's nudge (+RF_DECAY_NUDGE) must
bring every pair that the plain round trip gets wrong back to itself (about 5.1 million do).
"""

import numpy as np

from lava_proprio.deploy.netx_file import RF_DECAY_NUDGE, rf_decay_roundtrip

P_SCALE = 1 << 12


def test_the_array_round_trip_is_the_scalar_one():
    rng = np.random.default_rng(0)
    s = rng.integers(1, 2896, 300).astype(float)
    c = rng.integers(0, 2896, 300).astype(float)
    for offset in (0.0, RF_DECAY_NUDGE):
        got = rf_decay_roundtrip(s + offset, c + offset)
        for k in range(s.size):
            assert rf_decay_roundtrip(s[k] + offset, c[k] + offset) == (got[0][k], got[1][k])


def test_the_nudge_fixes_every_pair_of_the_grid():
    cos_all = np.arange(P_SCALE, dtype=np.float64)
    total = broken = still_broken = 0
    for s in range(1, P_SCALE):
        cos = cos_all[s * s + cos_all ** 2 <= (P_SCALE - 1) ** 2]
        if cos.size == 0:
            break
        sin = np.full(cos.size, float(s))
        total += cos.size
        a, b = rf_decay_roundtrip(sin, cos)
        off = (a != sin) | (b != cos)
        broken += int(off.sum())
        a, b = rf_decay_roundtrip(sin[off] + RF_DECAY_NUDGE, cos[off] + RF_DECAY_NUDGE)
        still = (a != sin[off]) | (b != cos[off])
        still_broken += int(still.sum())
        assert not still.any(), f"sinDecay {s}, cosDecay {cos[off][still][:5]}: nudge does not help"
    assert total > 13_000_000
    assert broken > 1_000_000  # the plain round trip really is off for many pairs
    assert still_broken == 0
