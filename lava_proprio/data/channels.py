"""The spike channel layout of a dataset file (sensor, spindle, afferent).

``encode_dataset`` records the layout (:meth:`Population.layout
<lava_proprio.encoding.population.Population.layout>`) in the file's encoder
settings; :func:`spike_layout` reads it back, and everything downstream (models,
export, verify, run, the Decision, figures) takes the number of spike channels
and their meaning from it. Files without a recorded layout (written before
population coding, or with spikes from elsewhere) hold one spindle per sensor:
``2 * C`` channels.
"""

from __future__ import annotations

__all__ = ["spike_layout", "spike_population"]


def spike_layout(encoder: dict | None, n_sensors: int, n_spike_channels: int | None = None,
                 path=None) -> dict:
    """The layout dict of a file's spikes.

    Parameters
    ----------
    encoder : dict or None
        The file's encoder settings (``ProprioData.encoder``); its ``layout``
        entry if present, else one spindle per sensor.
    n_sensors : int
        Sensor channels of the file.
    n_spike_channels : int, optional
        Spike channels actually stored; checked against the layout.
    path : optional
        File named in errors.

    Raises
    ------
    ValueError
        Where the layout disagrees with the sensors or the stored channels.
    """
    from lava_proprio.encoding.population import LAYOUT_ORDER, Population  # numpy only, but the package
    # import loads the compiled kernel: only files with spikes pay for it

    where = f"{path}: " if path is not None else ""
    layout = dict((encoder or {}).get("layout") or Population(1).layout(n_sensors))
    if layout.get("order", LAYOUT_ORDER) != LAYOUT_ORDER:
        raise ValueError(f"{where}spike layout order {layout.get('order')!r} is not {LAYOUT_ORDER!r}")
    population = Population.from_layout(layout)
    if int(layout.get("n_sensors", n_sensors)) != n_sensors:
        raise ValueError(f"{where}the spike layout is for {layout['n_sensors']} sensors, the file has "
                         f"{n_sensors}")
    expected = population.n_outputs(n_sensors)
    if n_spike_channels is not None and int(n_spike_channels) != expected:
        raise ValueError(f"{where}{n_spike_channels} spike channels, but the layout ({n_sensors} sensors x "
                         f"{population.n} spindles x 2 afferents) has {expected}")
    layout.update(n_sensors=n_sensors, channels=expected, afferents_per_sensor=population.n,
                  gamma_spread=list(population.gamma_spread), order=LAYOUT_ORDER)
    return layout


def spike_population(encoder: dict | None) -> Population:
    """The :class:`Population` of a file's encoder settings (one spindle if none recorded)."""
    from lava_proprio.encoding.population import Population

    return Population.from_layout((encoder or {}).get("layout"))
