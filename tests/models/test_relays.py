"""The clock relays: with ``time_cell_relay="default"`` both SNNs' first layers pass the clock on
as the same spike train, one relay spike per time-cell spike, so their second layers read the
same clock and the ablation differs in the feature neurons' type alone."""

import numpy as np
import pytest
import torch

from lava_proprio.models import CubaSNN, HybridSNN
from lava_proprio.models.snn import CPU_NETWORK, RELAY_WEIGHTS

STEPS = 3000


def _relay_and_clock(model, steps=STEPS):
    """The relays' spikes (relays, steps) and their time cells' (the same shape) on silent afferents."""
    model.eval()
    with torch.no_grad():
        first_input = model.with_clock(torch.zeros(1, model.n_inputs, steps))
        out = model.blocks[0](first_input)
    k = model.n_relays
    return out[0, :k].numpy().astype(bool), first_input[0, model.n_inputs: model.n_inputs + k].numpy().astype(bool)


@pytest.mark.parametrize("network", [{**CPU_NETWORK, "time_cell_relay": "default"},
                                     {"time_cells": 24, "time_cell_relay": "default"}],
                         ids=["cpu-preset-neurons", "constructor-neurons"])
def test_both_first_layers_relay_the_clock_one_to_one(network):
    trains = {}
    for cls in (HybridSNN, CubaSNN):
        torch.manual_seed(0)
        model = cls(8, 3, hidden=(64, 32), time_cell_span=STEPS, **network)
        assert model.relay_weight == RELAY_WEIGHTS[model.first_layer] and model.n_relays == 24
        relay, clock = _relay_and_clock(model)
        np.testing.assert_array_equal(relay.sum(axis=1), clock.sum(axis=1))  # one spike per time-cell spike
        # one step behind the clock once the first spikes of each window have settled
        settled = np.zeros_like(clock)
        settled[:, 1:] = clock[:, :-1]
        for j in range(24):
            on = np.flatnonzero(clock[j])
            if len(on) > 3:
                start = on[2] + 1
                np.testing.assert_array_equal(relay[j, start:on[-1] + 2], settled[j, start:on[-1] + 2])
        trains[cls] = relay
    # so the second layers of the two networks read the same clock, but for the first two
    # relay spikes of each time cell's window (a CUBA relay needs 4 and 2 steps for them)
    differ = trains[HybridSNN] != trains[CubaSNN]
    assert differ.sum(axis=1).max() <= 4 and differ.any()


def test_a_cuba_relay_at_the_resonators_weight_fires_more_than_once():
    """Why the weights differ: a CUBA neuron integrates its 4 ms synaptic current."""
    model = CubaSNN(8, 3, hidden=(64, 32), time_cell_span=STEPS, **{**CPU_NETWORK, "time_cell_relay": 1.0})
    relay, clock = _relay_and_clock(model)
    assert relay.sum() > 2 * clock.sum()


def test_relays_without_a_clock_and_bad_weights():
    assert CubaSNN(8, 3, hidden=(16, 16), time_cell_relay="default").n_relays == 0
    for bad in (-1.0, float("nan"), "strong"):
        for time_cells in (4, 0):  # refused with or without a clock to relay
            with pytest.raises(ValueError, match="time_cell_relay"):
                CubaSNN(8, 3, hidden=(16, 16), time_cells=time_cells, time_cell_relay=bad)
