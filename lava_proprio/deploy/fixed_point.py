"""Integer (fixed-point) dynamics of an exported SNN (numpy arrays, numba loops).

This is the one implementation of the deployed network's arithmetic: the
fused Lava ProcessModel (:mod:`lava_proprio.deploy.models`) calls
:meth:`FixedPointNetwork.step` every time step, and the batch API
:meth:`FixedPointNetwork.run` loops over the same method.

The arithmetic is SLAYER's fixed-point forward pass (lava-dl 0.6.0,
``slayer/neuron/dynamics/{leaky_integrator,resonator}.py``), written on
hardware-scaled integers, i.e. on the same numbers Lava's ``fixed_pt``
models (``lava.proc.lif`` / ``lava.proc.rf_iz``) hold:

* synaptic input ``a = sum(w_int over spiking inputs)`` (8-bit weights as
  written by ``export_hdf5``), left-shifted by 6 (``state_exp``);
* decays on 12 bits, products rounded toward zero
  (``sign(x) * (|x| >> 12)``, SLAYER's ``right_shift_to_zero``);
* CUBA: ``u = rtz(u * (4096 - iDecay)) + a``; ``v = rtz(v * (4096 - vDecay)) + u``;
  spike when ``v > vThMant << 6``; ``v = 0`` after a spike;
* RF-IZ: ``re' = rtz(cos*re) - rtz(sin*im) + a_re``;
  ``im' = rtz(sin*re) + rtz(cos*im) + a_im``; spike when ``im' >= vThMant << 6``;
  after a spike ``re = 0`` and ``im = vth - 1``;
* one time step of delay per layer: layer ``l`` at step ``t`` integrates the
  spikes layer ``l-1`` emitted at ``t-1`` (lava's ``Dense`` buffer; SLAYER's
  ``delay_shift=True``);
* axonal delays (``LayerSpec.input_delay``): input ``i`` of a layer reaches it
  ``input_delay[i]`` steps later still, i.e. at ``t - 1 - input_delay[i]``
  (SLAYER's ``axon.Delay`` on the previous block's output; netx's
  ``DelayDense`` with that delay on every synapse of input ``i``).

SLAYER's states are unbounded int64; Loihi's (and Lava's fixed-point models')
are 24-bit registers: the CUBA current wraps around, the voltage and the
resonator states saturate. ``limits='loihi'`` applies those limits, the
default ``limits='slayer'`` does not. The two only differ once a state
leaves +-2**23 (2048 in SLAYER's units, where a threshold is about 1).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np

from lava_proprio.timebase import MAX_AXON_DELAY

#: Decay and sin/cos parameters are 12-bit fractions.
DECAY_BITS = 12
DECAY_UNITY = 1 << DECAY_BITS
#: Synaptic input and thresholds are MSB-aligned by 6 bits in the neuron.
STATE_EXP = 6
#: Loihi's state registers are 24 bits wide.
MAX_STATE = 1 << 23

LIMITS = ("slayer", "loihi")


@numba.njit(cache=True, inline="always")
def _rtz(x):
    """``x / 4096`` rounded toward zero (SLAYER's ``right_shift_to_zero``)."""
    q = abs(x) >> DECAY_BITS
    return -q if x < 0 else q


@numba.njit(cache=True)
def _synapse(wt, pre, a):
    """``a = sum of wt[i] over the inputs i that spiked`` (wt is (in, out))."""
    a[:] = 0
    for i in range(pre.size):
        if pre[i]:
            a += wt[i]


@numba.njit(cache=True)
def _delayed(history, pos, delay, out):
    """``out[i]``: input ``i`` as it was ``delay[i]`` steps ago (``history[pos]`` is now)."""
    depth = history.shape[0]
    for i in range(out.size):
        out[i] = history[(pos - delay[i]) % depth, i]


@numba.njit(cache=True)
def _cuba_step(u, v, a, i_decay, v_decay, vth, loihi, s):
    for n in range(u.size):
        un = _rtz(u[n] * (DECAY_UNITY - i_decay)) + (a[n] << STATE_EXP)
        if loihi:  # Lava's LIF wraps the 24-bit current ...
            if un > MAX_STATE:
                un -= 2 * MAX_STATE
            elif un <= -MAX_STATE:
                un += 2 * MAX_STATE
        vn = _rtz(v[n] * (DECAY_UNITY - v_decay)) + un
        if loihi:  # ... and saturates the voltage
            vn = min(max(vn, -MAX_STATE + 1), MAX_STATE - 1)
        s[n] = vn > vth
        u[n] = un
        v[n] = 0 if s[n] else vn


@numba.njit(cache=True)
def _rf_iz_step(re, im, a_re, a_im, sin_decay, cos_decay, vth, loihi, s):
    for n in range(re.size):
        r, i = re[n], im[n]
        rn = _rtz(cos_decay * r) - _rtz(sin_decay * i) + (a_re[n] << STATE_EXP)
        imn = _rtz(sin_decay * r) + _rtz(cos_decay * i) + (a_im[n] << STATE_EXP)
        if loihi:
            rn = min(max(rn, -MAX_STATE + 1), MAX_STATE - 1)
            imn = min(max(imn, -MAX_STATE + 1), MAX_STATE - 1)
        s[n] = imn >= vth
        if s[n]:  # Izhikevich reset: real part to 0, imaginary just below threshold
            re[n] = 0
            im[n] = vth - 1
        else:
            re[n] = rn
            im[n] = imn


@numba.njit(cache=True)
def _neuron_settle(rf_iz, d1, d2, limit):
    """Steps until a neuron with no input is at rest (both states 0) from its largest 24-bit
    states, the worst of the four sign combinations; -1 if not within ``limit`` (a state
    that never decays). CUBA: ``d1, d2`` = current and voltage decay; RF-IZ: sin and cos."""
    worst = 0
    for s1 in (-1, 1):
        for s2 in (-1, 1):
            x, y = s1 * (MAX_STATE - 1), s2 * (MAX_STATE - 1)
            t = 0
            while (x != 0 or y != 0) and t < limit:
                if rf_iz:  # re, im rotate and shrink
                    x, y = _rtz(d2 * x) - _rtz(d1 * y), _rtz(d1 * x) + _rtz(d2 * y)
                else:      # u decays; v decays, takes u and saturates
                    x = _rtz(x * (DECAY_UNITY - d1))
                    y = min(max(_rtz(y * (DECAY_UNITY - d2)) + x, -MAX_STATE + 1), MAX_STATE - 1)
                t += 1
            if x != 0 or y != 0:
                return -1
            worst = max(worst, t)
    return worst


def settle_steps(layers, limit: int = 1 << 20) -> int | None:
    """Steps of silent input after which every state of the network is 0, whatever it was.

    An upper bound: each layer's neurons decay from their largest 24-bit state once the
    layer before is silent, then its spikes and axonal delays drain (one step per layer
    and the longest delay). It is how long to pause between two trials where the
    neurons cannot be reset (netx's processes); None if some state never decays
    (a decay of 0) or not within ``limit`` steps.
    """
    total = 0
    for L in layers:
        if L.kind == "cuba":
            t = _neuron_settle(False, L.i_decay, L.v_decay, limit)
        else:
            t = _neuron_settle(True, L.sin_decay, L.cos_decay, limit)
        if t < 0:
            return None
        total += t + 1 + (0 if L.input_delay is None else int(L.input_delay.max()))
    return total if total <= limit else None


@dataclass
class LayerSpec:
    """Integer parameters of one dense layer, as netx reads them.

    Parameters
    ----------
    kind : {'cuba', 'rf_iz'}
        Neuron model.
    weight : np.ndarray
        int64 (out, in) weights; for 'rf_iz' the real part.
    vth_mant : int
        ``vThMant`` (threshold * 64).
    weight_imag : np.ndarray or None
        int64 (out, in) imaginary weights of an 'rf_iz' layer.
    i_decay, v_decay : int
        CUBA current and voltage decays (12-bit).
    sin_decay, cos_decay : int
        RF-IZ decays (12-bit), ``(1 - decay) * sin/cos(2 pi / period)``.
    input_delay : np.ndarray or None
        Axonal delay (steps, ``0..MAX_AXON_DELAY``) of each of the layer's inputs,
        on top of the one step every layer has; None: none.
    """

    kind: str
    weight: np.ndarray
    vth_mant: int
    weight_imag: np.ndarray | None = None
    i_decay: int = 0
    v_decay: int = 0
    sin_decay: int = 0
    cos_decay: int = 0
    input_delay: np.ndarray | None = None

    def __post_init__(self):
        if self.kind not in ("cuba", "rf_iz"):
            raise ValueError(f"unsupported neuron kind {self.kind!r} (expected 'cuba' or 'rf_iz')")
        self.weight = np.asarray(self.weight, dtype=np.int64)
        if self.weight.ndim != 2:
            raise ValueError(f"weight must be (out, in), got shape {self.weight.shape}")
        if self.kind == "rf_iz":
            if self.weight_imag is None:
                raise ValueError("an rf_iz layer needs weight_imag")
            self.weight_imag = np.asarray(self.weight_imag, dtype=np.int64)
            if self.weight_imag.shape != self.weight.shape:
                raise ValueError(
                    f"weight_imag shape {self.weight_imag.shape} != weight shape {self.weight.shape}"
                )
        if self.input_delay is not None:
            d = np.asarray(self.input_delay)
            if d.shape != (self.n_in,):
                raise ValueError(f"input_delay must hold one delay per input ({self.n_in}), got shape {d.shape}")
            if d.min() < 0 or d.max() > MAX_AXON_DELAY or not np.array_equal(d, np.round(d)):
                raise ValueError(f"input_delay has delays outside whole steps 0..{MAX_AXON_DELAY} "
                                 f"(range {d.min()}..{d.max()})")
            self.input_delay = d.astype(np.int64) if d.any() else None  # all zero: no delay line

    @property
    def n_in(self) -> int:
        return int(self.weight.shape[1])

    @property
    def n_out(self) -> int:
        return int(self.weight.shape[0])


@dataclass
class _LayerState:
    # transposed weights: row i holds input i's fan-out (contiguous gather)
    wt: np.ndarray
    wt_imag: np.ndarray | None
    a: np.ndarray = field(default=None)       # buffered synaptic input (real)
    a_imag: np.ndarray = field(default=None)  # buffered synaptic input (imag)
    x: np.ndarray = field(default=None)       # u (cuba) or re (rf_iz)
    y: np.ndarray = field(default=None)       # v (cuba) or im (rf_iz)
    s: np.ndarray = field(default=None)       # last output spikes (bool)
    history: np.ndarray = field(default=None)  # (max delay + 1, n_in) recent inputs (delayed layers)
    delayed: np.ndarray = field(default=None)  # this step's delayed inputs
    pos: int = 0                               # row of ``history`` written last


class FixedPointNetwork:
    """Stateful integer simulation of a feed-forward dense SNN.

    Parameters
    ----------
    layers : list of LayerSpec
        Layers in order; ``layers[l].n_in == layers[l-1].n_out``.
    limits : {'slayer', 'loihi'}
        'slayer': unbounded states (bit-exact with SLAYER's forward pass);
        'loihi': 24-bit wrap/saturation of Lava's fixed-point neuron models.
    """

    def __init__(self, layers: list[LayerSpec], limits: str = "slayer"):
        if not layers:
            raise ValueError("a network needs at least one layer")
        if limits not in LIMITS:
            raise ValueError(f"limits must be one of {LIMITS}, got {limits!r}")
        for k in range(1, len(layers)):
            if layers[k].n_in != layers[k - 1].n_out:
                raise ValueError(
                    f"layer {k} expects {layers[k].n_in} inputs but layer {k - 1} has "
                    f"{layers[k - 1].n_out} neurons"
                )
        self.layers = list(layers)
        self.limits = limits
        self._state = [
            _LayerState(
                wt=np.ascontiguousarray(L.weight.T),
                wt_imag=None if L.weight_imag is None else np.ascontiguousarray(L.weight_imag.T),
            )
            for L in self.layers
        ]
        self.reset()

    @property
    def n_inputs(self) -> int:
        return self.layers[0].n_in

    @property
    def n_outputs(self) -> int:
        return self.layers[-1].n_out

    def reset(self) -> None:
        """Zero every state, including the spikes in flight between layers."""
        for L, st in zip(self.layers, self._state):
            n = L.n_out
            st.a = np.zeros(n, np.int64)
            st.a_imag = np.zeros(n, np.int64) if L.kind == "rf_iz" else None
            st.x = np.zeros(n, np.int64)
            st.y = np.zeros(n, np.int64)
            st.s = np.zeros(n, bool)
            if L.input_delay is not None:
                st.history = np.zeros((int(L.input_delay.max()) + 1, L.n_in), bool)
                st.delayed = np.zeros(L.n_in, bool)
                st.pos = 0

    def step(self, spikes_in) -> np.ndarray:
        """Advance one time step; returns the output layer's spikes (bool).

        Parameters
        ----------
        spikes_in : array-like, shape (n_inputs,)
            Input spikes of this step (non-zero = spike).
        """
        loihi = self.limits == "loihi"
        # every neuron integrates what its synapse buffered last step ...
        for L, st in zip(self.layers, self._state):
            vth = L.vth_mant << STATE_EXP
            if L.kind == "cuba":
                _cuba_step(st.x, st.y, st.a, L.i_decay, L.v_decay, vth, loihi, st.s)
            else:
                _rf_iz_step(st.x, st.y, st.a, st.a_imag, L.sin_decay, L.cos_decay, vth, loihi,
                            st.s)
        # ... then every synapse buffers this step's presynaptic spikes
        pre = np.asarray(spikes_in).reshape(-1) != 0
        for k, (L, st) in enumerate(zip(self.layers, self._state)):
            if k > 0:
                pre = self._state[k - 1].s
            if st.history is not None:  # an axonal delay line: what arrives now left d steps ago
                st.pos = (st.pos + 1) % st.history.shape[0]
                st.history[st.pos] = pre
                _delayed(st.history, st.pos, L.input_delay, st.delayed)
                pre = st.delayed
            _synapse(st.wt, pre, st.a)
            if st.wt_imag is not None:
                _synapse(st.wt_imag, pre, st.a_imag)
        return self._state[-1].s

    def run(self, spikes: np.ndarray, reset: bool = True) -> np.ndarray:
        """Output spikes for input spikes; batch API over :meth:`step`.

        Parameters
        ----------
        spikes : np.ndarray
            (n_inputs, T) or (N, n_inputs, T); each trial starts from rest.
        reset : bool
            Reset the state before (each) trial.

        Returns
        -------
        np.ndarray
            bool (n_outputs, T) or (N, n_outputs, T).
        """
        x = np.asarray(spikes)
        if x.ndim == 2:
            return self.run(x[None], reset=reset)[0]
        if x.ndim != 3 or x.shape[1] != self.n_inputs:
            raise ValueError(
                f"expected spikes shaped (trials, {self.n_inputs}, steps), got {x.shape}"
            )
        out = np.zeros((x.shape[0], self.n_outputs, x.shape[2]), bool)
        for n in range(x.shape[0]):
            if reset:
                self.reset()
            for t in range(x.shape[2]):
                out[n, :, t] = self.step(x[n, :, t])
        return out
