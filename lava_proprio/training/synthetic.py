"""Small synthetic tasks for tests, the notebook and benchmarks.

Each task is built so that only what a model claims to use separates the
classes: ``timing_spikes`` gives every class the same spike count on every
channel (only the timing differs), ``rate_spikes`` differs only in rates,
``shape_raw`` differs only in the shape of the raw curves, ``order_spikes``
only in the order of two rate phases (a task that needs memory).
"""

from __future__ import annotations

import numpy as np

from lava_proprio.errors import whole_number


def timing_spikes(n_per_class: int, n_classes: int = 3, n_channels: int = 8, steps: int = 200,
                  spikes_per_channel: int = 12, silent_ms: int = 0, seed: int = 0):
    """Spike trains whose classes differ only in temporal structure.

    Class c fires each channel's ``spikes_per_channel`` spikes in bursts of
    ``2**c`` spikes, 1 ms apart, the bursts evenly spread with a random phase:
    class 0 is regular, higher classes are burstier. Counts per channel are
    identical across classes, so a rate code cannot separate them.
    ``silent_ms`` leaves the first milliseconds empty (no information yet).

    Returns
    -------
    spikes : bool (N, n_channels, steps), labels : int64 (N,)
    """
    rng = np.random.default_rng(seed)
    n = n_per_class * n_classes
    spikes = np.zeros((n, n_channels, steps), dtype=bool)
    labels = np.repeat(np.arange(n_classes), n_per_class)
    span = steps - silent_ms
    for i, c in enumerate(labels):
        burst = 2 ** int(c)
        n_bursts = max(spikes_per_channel // burst, 1)
        period = span // n_bursts
        if period < burst + 1:
            raise ValueError("steps too short for the requested bursts")
        for ch in range(n_channels):
            phase = rng.integers(0, period - burst + 1)
            starts = silent_ms + phase + period * np.arange(n_bursts)
            times = (starts[:, None] + np.arange(burst)[None, :]).ravel()
            spikes[i, ch, times[times < steps]] = True
    return spikes, labels


def rate_spikes(n_per_class: int, n_classes: int = 3, n_channels: int = 8, steps: int = 300,
                low_hz: float = 10.0, high_hz: float = 60.0, silent_ms: int = 0, seed: int = 0):
    """Poisson spike trains; class c fires channels ``c, c+n_classes, ...`` at ``high_hz``."""
    rng = np.random.default_rng(seed)
    labels = np.repeat(np.arange(n_classes), n_per_class)
    rates = np.full((len(labels), n_channels), low_hz)
    for i, c in enumerate(labels):
        rates[i, c::n_classes] = high_hz
    spikes = rng.random((len(labels), n_channels, steps)) < (rates[..., None] / 1000.0)
    spikes[..., :silent_ms] = False
    return spikes, labels


def shape_raw(n_per_class: int, n_classes: int = 3, n_channels: int = 4, samples: int = 105,
              sample_rate_hz: float = 350.0, noise: float = 0.1, seed: int = 0):
    """Raw stretch-like readings; class c is a sinusoid of ``c + 1`` cycles per trial.

    Every class has the same mean and amplitude; only the shape over time
    differs. Each trial gets a random amplitude (0.8..1.2) and Gaussian noise.
    """
    rng = np.random.default_rng(seed)
    labels = np.repeat(np.arange(n_classes), n_per_class)
    t = np.arange(samples) / samples
    raw = np.empty((len(labels), n_channels, samples), dtype=np.float32)
    for i, c in enumerate(labels):
        amp = rng.uniform(0.8, 1.2, size=(n_channels, 1))
        raw[i] = 0.5 + 0.3 * amp * np.sin(2 * np.pi * (c + 1) * t)[None, :] \
            + noise * rng.standard_normal((n_channels, samples))
    return raw, labels


def grasp_raw(n_per_class: int, n_classes: int = 3, n_channels: int = 4, samples: int = 105,
              sample_rate_hz: float = 350.0, noise: float = 0.02, seed: int = 0):
    """Raw readings of a grasp: each finger stretches from 0 to a class-dependent plateau.

    Class c closes every finger to ``0.3 + 0.6 * c / (n_classes - 1)`` (x a
    random 0.9..1.1 per finger and trial) over the first third of the trial,
    then holds; Gaussian noise on top. Bigger objects stop the fingers earlier,
    so the classes differ in how far, and how fast, the sensors stretch.
    """
    rng = np.random.default_rng(seed)
    labels = np.repeat(np.arange(n_classes), n_per_class)
    ramp = np.minimum(np.arange(samples) / max(samples / 3.0, 1.0), 1.0)
    raw = np.empty((len(labels), n_channels, samples), dtype=np.float32)
    for i, c in enumerate(labels):
        level = (0.3 + 0.6 * c / max(n_classes - 1, 1)) * rng.uniform(0.9, 1.1, size=(n_channels, 1))
        raw[i] = level * ramp[None, :] + noise * rng.standard_normal((n_channels, samples))
    return raw, labels


def write_synthetic_dataset(path, n_per_class: int = 15, n_classes: int = 3, n_sensors: int = 4,
                            steps: int = 300, sample_rate_hz: float = 350.0, with_spikes: bool = True,
                            seed: int = 0, raw_kind: str = "shape") -> str:
    """A small dataset file: ``shape_raw`` (or ``grasp_raw``) readings with ``timing_spikes`` spikes.

    The raw readings and the spikes are made independently (the spikes are
    not an encoding of the readings): each task tests what its models claim.
    With ``with_spikes=False`` the file holds readings only, ready for
    :func:`lava_proprio.data.encode_dataset`. Written with
    :func:`lava_proprio.data.write_data`.
    """
    from lava_proprio.data import ProprioData, write_data

    samples = int(round(steps * sample_rate_hz / 1000.0))
    makers = {"shape": shape_raw, "grasp": grasp_raw}
    if raw_kind not in makers:
        raise ValueError(f"raw_kind must be one of {sorted(makers)}, got {raw_kind!r}")
    raw, labels = makers[raw_kind](n_per_class, n_classes, n_sensors, samples, sample_rate_hz, seed=seed)
    spikes = None
    if with_spikes:
        spikes, labels_s = timing_spikes(n_per_class, n_classes, 2 * n_sensors, steps, seed=seed)
        assert (labels_s == labels).all()
    data = ProprioData(
        raw=raw, labels=labels, sample_rate_hz=float(sample_rate_hz),
        label_names=[f"object{c}" for c in range(n_classes)],
        channel_names=[f"sensor{s}" for s in range(n_sensors)],
        calibration=np.stack([raw.min(axis=(0, 2)), raw.max(axis=(0, 2))], axis=1).astype(np.float64),
        lengths=np.full(len(labels), samples, dtype=np.int64),
        spikes=spikes, spike_lengths=None if spikes is None else np.full(len(labels), steps, dtype=np.int64),
        encoder=None if spikes is None else {"synthetic": "timing_spikes", "seed": int(seed)},
        attrs={"kind": "imported", "source": "lava_proprio.training.synthetic"},
    )
    write_data(path, data)
    return str(path)


def grasp_spikes(n_per_class: int, n_classes: int = 3, n_sensors: int = 4, duration_ms: int = 600,
                 sample_rate_hz: float = 350.0, seed: int = 0):
    """Spindle spikes of :func:`grasp_raw` grasps, encoded by the real encoder.

    The readings span [0, 1] (calibration [0, 1] per sensor) and go through
    :func:`lava_proprio.encoding.encode`, so the classes differ the way the
    simulator's do: by 10-30 % changes of 50-200 Hz afferent rates on top of
    Poisson noise, not by any spike pattern of their own.

    Returns
    -------
    spikes : bool (N, 2 * n_sensors, duration_ms), labels : int64 (N,)
    """
    from lava_proprio.encoding import encode

    samples = int(round(duration_ms * sample_rate_hz / 1000.0))
    raw, labels = grasp_raw(n_per_class, n_classes, n_sensors, samples, sample_rate_hz, seed=seed)
    calibration = np.tile([0.0, 1.0], (n_sensors, 1))
    spikes = encode(np.clip(raw, 0.0, 1.0), sample_rate_hz, calibration=calibration, seed=seed)
    return spikes, labels


#: Window (ms) on whose grid :func:`order_spikes` makes every window statistic class-blind.
ORDER_WINDOW_MS = 200


def order_spikes(n_per_class: int, n_channels: int = 8, phase_ms: int = 1000, low_hz: float = 20.0,
                 high_hz: float = 80.0, seed: int = 0):
    """Two classes that differ only in the order of two rate phases: a task that needs memory.

    Construction (exact). A trial is four phases of ``phase_ms`` each, on
    ``n_channels`` channels (an even number), 1 ms steps:

    ========  =======  =======  =======  =======
    class     phase 1  phase 2  phase 3  phase 4
    ========  =======  =======  =======  =======
    0         A        A        B        A
    1         A        B        A        A
    ========  =======  =======  =======  =======

    so phases 2 and 3 hold the two phases A and B in opposite orders, framed
    by an A phase on either side. In phase A the first half of the channels
    fires at ``low_hz`` and the second half at ``high_hz``; phase B swaps the
    halves (the summed input rate is the same in both). Each channel fires
    *exactly* ``round(rate * phase_ms / 1000)`` spikes in each phase, at
    distinct steps drawn uniformly at random (without replacement), anew for
    every trial, phase and channel.

    What that makes equal across the classes:

    * **Whole-trial counts**: every channel has the same spike count in every
      trial of both classes (three A phases and one B phase each), so a
      classifier of whole-trial counts is at chance.
    * **Every 200 ms window**: with ``phase_ms`` a multiple of 200, every
      window of the 200 ms grid lies inside one phase, and its spikes are
      distributed as an A window or a B window (of a given position inside
      its phase); each class has the same number of each, so pooled over
      positions a window's statistics do not depend on the class.
    * **Every span shorter than a phase**: both classes start (from rest) with
      an A phase and end with one, and have one phase boundary of each kind
      (A|A, A|B, B|A) on the same phase grid. Any statistic of the input over
      a span of less than ``phase_ms`` (a transient at the trial's start, the
      direction of a rate change) has the same distribution in both classes,
      only at other times.

    So a network that forgets within less than ``phase_ms`` and decides by its
    whole-trial output counts gets identically distributed counts for both
    classes: it is at chance. What separates them is *when* the B phase came
    (one phase after the start, or one before the end): telling that takes a
    memory of at least a phase. Classifiers that are told the time (counts in
    time-ordered windows, as :class:`~lava_proprio.models.KNNSpike` uses)
    separate the classes easily.

    Returns
    -------
    spikes : bool (N, n_channels, 4 * phase_ms), labels : int64 (N,)
        Class 0 trials first, then class 1.
    """
    n_per_class = whole_number(n_per_class, "n_per_class")
    n_channels = whole_number(n_channels, "n_channels", minimum=2)
    if n_channels % 2:
        raise ValueError(f"n_channels must be an even number >= 2, got {n_channels}")
    phase_ms = whole_number(phase_ms, "phase_ms")
    if not 0 <= low_hz <= high_hz <= 1000:
        raise ValueError(f"need 0 <= low_hz <= high_hz <= 1000, got {low_hz}, {high_hz}")
    half = n_channels // 2
    n_spikes = {"A": np.array([low_hz] * half + [high_hz] * half) * phase_ms / 1000.0}
    n_spikes["B"] = n_spikes["A"][::-1]
    n_spikes = {k: np.round(v).astype(int) for k, v in n_spikes.items()}
    orders = ("AABA", "ABAA")
    rng = np.random.default_rng(seed)
    labels = np.repeat(np.arange(2), n_per_class)
    spikes = np.zeros((len(labels), n_channels, 4 * phase_ms), dtype=bool)
    for i, c in enumerate(labels):
        for p, phase in enumerate(orders[c]):
            for ch in range(n_channels):
                times = rng.choice(phase_ms, size=n_spikes[phase][ch], replace=False)
                spikes[i, ch, p * phase_ms + times] = True
    return spikes, labels
