"""The deployment graph: source -> SpindleEncoder -> network -> Decision.

::

    FileSource / SensorSource --s_out--> SpindleEncoder --s_out--> network --out--> Decision
          |  (file only)  trial_out ----> trial_in (encoder, network, Decision)

    SensorSource(encoding='device') --spikes_out--> network --out--> Decision

With ``encoding='device'`` the board encodes (firmware/, docs/hardware.md): its
spikes go straight into the network and the PC's SpindleEncoder is left out.

``network`` is the :class:`~lava_proprio.deploy.fused_network.FusedNetwork` (default:
all layers in one process, fast enough for 1 kHz on a CPU) or netx's own
per-layer processes (``network='netx'``: the path to Loihi 2).
"""

from __future__ import annotations

import os
import re
import time
from dataclasses import dataclass, field

import numpy as np

from lava_proprio.deploy.netx_file import ModelInfo, read_netx
from lava_proprio.errors import whole_number

NETWORKS = ("fused", "netx")
_TRIALS_RE = re.compile(r"^\s*\d+(\s*-\s*\d+)?(\s*,\s*\d+(\s*-\s*\d+)?)*\s*$")


@dataclass
class SourceSpec:
    kind: str                       # 'file' or 'serial'
    target: str                     # dataset path or pyserial URL
    trials: list[int] | None = None


def parse_trials(text: str) -> list[int]:
    """'0-4,7,9' -> [0, 1, 2, 3, 4, 7, 9] (ranges inclusive)."""
    if not _TRIALS_RE.match(text):
        raise ValueError(f"bad trial list {text!r} (expected e.g. 0-4,7,9)")
    out = []
    for part in text.split(","):
        if "-" in part:
            a, b = (int(v) for v in part.split("-"))
            if b < a:
                raise ValueError(f"bad trial range {part.strip()!r} (end before start)")
            out.extend(range(a, b + 1))
        else:
            out.append(int(part))
    return out


def parse_source(spec: str) -> SourceSpec:
    """``file:DATA.h5[:TRIALS]`` or ``serial:URL`` (any pyserial URL)."""
    if spec.startswith("file:"):
        rest = spec[len("file:"):]
        trials = None
        head, sep, tail = rest.rpartition(":")
        if sep and head and _TRIALS_RE.match(tail):
            rest, trials = head, parse_trials(tail)
        elif sep and head and not os.path.exists(rest) and os.path.exists(head):
            raise ValueError(f"source {spec!r}: {tail!r} is not a list of trials (expected e.g. 0-4,7,9; "
                             f"trials are counted from 0)")
        if not rest:
            raise ValueError(f"source {spec!r}: no dataset path after 'file:'")
        return SourceSpec("file", rest, trials)
    if spec.startswith("serial:"):
        url = spec[len("serial:"):]
        if not url:
            raise ValueError(f"source {spec!r}: no URL after 'serial:'")
        return SourceSpec("serial", url)
    raise ValueError(f"source {spec!r}: expected file:DATA.h5[:TRIALS] or serial:URL")


def encoder_settings(info: ModelInfo) -> dict:
    """Encoder keyword arguments recorded at export (seed, gammas, population, params)."""
    from lava_proprio.encoding.population import Population

    enc = dict(info.encoder or {})
    out = {}
    for key in ("seed", "gamma_dynamic", "gamma_static"):
        if key in enc:
            out[key] = enc[key]
    population = Population.from_layout(info.layout)  # the layout the network was trained on
    out["afferents_per_sensor"] = population.n
    out["gamma_spread"] = population.gamma_spread
    if enc.get("params"):
        from lava_proprio.encoding import SpindleParams

        p = enc["params"]
        out["params"] = SpindleParams.from_dict(p) if isinstance(p, dict) else p
    return out


@dataclass
class DeployGraph:
    """The wired processes of one deployment, and how long a file run lasts."""

    info: ModelInfo
    source: object
    encoder: object             # None when the board encodes (encoding='device')
    network: object
    decision: object            # the Process holding the Decision Vars
    spec: SourceSpec
    n_steps: int | None = None
    trials: list[int] | None = None
    labels: np.ndarray | None = None
    network_kind: str = "fused"
    #: The file's classes that are not among the model's: their trials play unlabelled.
    unknown_classes: list[str] = field(default_factory=list)
    _started: bool = field(default=False, repr=False)

    def run(self, num_steps: int | None = None, chunk: int | None = None,
            progress: bool = False) -> float:
        """Run (``num_steps`` or, for files, the whole schedule) under fixed_pt.

        Parameters
        ----------
        num_steps : int, optional
            Steps to run; default the file schedule.
        chunk : int, optional
            Run in pieces of this many steps (the graph pauses in between).
        progress : bool
            Show a tqdm bar (runs in chunks of 1000 steps unless ``chunk`` is given).

        Returns
        -------
        float
            Wall-clock seconds, including Lava's compilation and start-up.
        """
        from lava_proprio.run_config import SimConfig
        from lava_proprio.sensors.graph import run_steps

        n = num_steps if num_steps is not None else self.n_steps
        if n is None:
            raise ValueError("a serial source needs num_steps (it has no end)")
        if progress and chunk is None:
            chunk = 1000
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=int(n), desc="lava", unit="step")
        cfg = SimConfig(select_tag="fixed_pt")
        t0 = time.perf_counter()
        done = 0
        try:
            while done < n:
                k = n - done if chunk is None else min(chunk, n - done)
                self._started = True  # before run: a failed run must still be stopped
                try:
                    run_steps(self.decision, int(k), cfg)  # Ctrl-C: KeyboardInterrupt here only
                except RuntimeError:
                    # Lava says only "1 Exception(s) occurred"; a failed sensor wrote what happened
                    why = getattr(self.source, "error", None)
                    if why:
                        from lava_proprio.sensors import SensorError

                        raise SensorError(why.strip()) from None
                    raise
                done += k
                if bar is not None:
                    bar.update(int(k))
        finally:
            if bar is not None:
                bar.close()
        return time.perf_counter() - t0

    def results(self) -> dict:
        """Finished trials: 'history' rows (see Decision), 'counts', 'status'."""
        n = int(np.asarray(self.decision.n_done.get()).reshape(-1)[0])
        hist = np.asarray(self.decision.history.get()).astype(np.int64)
        counts = np.asarray(self.decision.history_counts.get()).astype(np.int64)
        status = np.asarray(self.decision.status.get()).astype(np.int64)
        m = min(n, hist.shape[0])
        return {"history": hist[:m], "counts": counts[:m], "status": status, "n_done": n}

    def stop(self) -> None:
        """Stop the runtime, also after a process failed (a disconnected sensor)."""
        if self._started:
            from lava_proprio.sensors.graph import stop_graph

            stop_graph(self.decision)
            self._started = False


def build_graph(model_path, source_spec, network: str = "fused", margin: int | str | None = "calibrated",
                pause_ms: int = 100, realtime: bool = False, reporter=None,
                window_ms: int | None = None, limits: str = "slayer",
                n_channels: int | None = None, serial_kwargs: dict | None = None,
                merge_decision: bool | None = None, encoding: str = "pc") -> DeployGraph:
    """Wire source -> SpindleEncoder -> network -> Decision for a model file.

    Parameters
    ----------
    model_path : path or NetxFile
        netx file written by :func:`~lava_proprio.deploy.export.export_netx`
        (or one already read with :func:`~lava_proprio.deploy.netx_file.read_netx`).
    source_spec : str or SourceSpec
        ``file:DATA.h5[:TRIALS]`` (trial list like ``0-9,12``) or ``serial:URL``.
    network : {'fused', 'netx'}
        One fused process, or netx's per-layer processes (RF-IZ decays fixed).
    margin : int, "calibrated" or None
        Early-decision margin in spikes; "calibrated" (default): the margin
        calibrated on the training trials at export
        (:attr:`~lava_proprio.deploy.netx_file.ModelInfo.early_margin`; a
        file without one takes no early decisions); None: no early decisions.
        The Decision counts up to the model's decision horizon
        (:attr:`~lava_proprio.deploy.netx_file.ModelInfo.decision_horizon`), as
        the trained model decides.
    pause_ms : int
        FileSource's pause between trials.
    realtime : bool
        Pace the graph at 1 kHz wall clock (Decision counts overruns).
    reporter : object, optional
        Live reporter for the Decision (see ``Decision``).
    window_ms : int, optional
        Decision window for serial sources (default: the trial length
        recorded at export, else 1000 ms).
    limits : {'slayer', 'loihi'}
        State limits of the fused network.
    merge_decision : bool, optional
        Run the Decision inside the fused network's process
        (:class:`~lava_proprio.deploy.fused_network.DecidingNetwork`): one Lava process
        fewer per step (1.7x the steps/s on 2 cores), same results. Default:
        True for the fused network; the netx network always feeds a separate
        :class:`~lava_proprio.deploy.decision.Decision` process.
    encoding : {'pc', 'device'}
        Serial sources only: ``'device'`` takes the board's own spikes
        (``SensorSource.spikes_out``) into the network instead of encoding its
        readings with a SpindleEncoder; a board that sends the other kind stops
        the graph with a clear error.
    """
    from lava_proprio.deploy.decision import Decision
    from lava_proprio.deploy.fixed_point import LIMITS
    from lava_proprio.deploy.fused_network import DecidingNetwork, FusedNetwork

    if network not in NETWORKS:
        raise ValueError(f"network must be one of {NETWORKS}, got {network!r}")
    netx = read_netx(model_path)
    model_path, info, layers = netx.path, netx.info, netx.layers
    spec = parse_source(source_spec) if isinstance(source_spec, str) else source_spec
    n_sensors = info.n_sensors
    if encoding not in ("pc", "device"):
        raise ValueError(f"encoding must be 'pc' or 'device', got {encoding!r}")
    if window_ms is not None:  # a file's trials are the windows, but a bad value is still refused
        whole_number(window_ms, "window_ms")
    if limits not in LIMITS:  # checked here, not first inside the running graph
        raise ValueError(f"limits must be one of {LIMITS}, got {limits!r}")
    if encoding == "device" and spec.kind != "serial":
        raise ValueError("encoding='device' takes the spikes of a board that encodes them: it needs a "
                         "serial:URL source")
    if encoding == "device" and info.time_cells:
        raise ValueError(f"{model_path}: the network reads {info.n_inputs - info.n_afferents} time cells, which "
                         f"the PC's SpindleEncoder appends; run it with encoding='pc'")
    if encoding == "device" and info.n_inputs != 2 * n_sensors:
        raise ValueError(f"{model_path}: the network takes {info.n_inputs} spike channels, but a board encodes "
                         f"one spindle per sensor ({2 * n_sensors} channels); run it with encoding='pc'")

    n_steps, labels, trials, unknown = None, None, None, []
    if spec.kind == "file":
        from lava_proprio.sensors import FileSource

        source = FileSource(spec.target, trials=spec.trials, pause_ms=pause_ms)
        if source.n_channels != n_sensors:
            raise ValueError(
                f"{spec.target}: {source.n_channels} sensor channels, but the model expects "
                f"{n_sensors} ({', '.join(info.channel_names)})"
            )
        fs = float(source.sample_rate_hz)
        if info.sample_rate_hz and abs(fs - float(info.sample_rate_hz)) > 1e-6:
            # the encoder works on the 1 ms grid either way; record the mismatch
            info.provenance["sample_rate_mismatch"] = [fs, float(info.sample_rate_hz)]
        trials = [int(t) for t in np.asarray(source.schedule.trials).reshape(-1)]
        labels = np.full(max(trials) + 1, -1, np.int64)
        labels[trials], unknown = labels_as_classes(np.asarray(source.labels).reshape(-1), source.label_names,
                                                    info.class_names)
        # one idle step after the last trial closes it in the Decision
        n_steps = int(source.schedule.total_steps) + 2
        trial_port = source.trial_out
    else:
        from lava_proprio.sensors import SensorSource

        # DeployGraph.run raises the source's failure as a SensorError: printed once, by the caller
        source = SensorSource(spec.target, n_channels=n_channels or n_sensors, encoding=encoding,
                              print_error=False, **(serial_kwargs or {}))
        trial_port = None

    window = None
    if trial_port is None:
        window = int(window_ms or info.trial_ms or 1000)
    if encoding == "device":
        encoder = None  # the board's spikes feed the network (its calibration is in its firmware)
    else:
        encoder = _spindle_encoder(info, spec, source, model_path, n_sensors, trial_port, window)
    if isinstance(margin, str):
        if margin != "calibrated":
            raise ValueError(f"margin must be a number of spikes, 'calibrated' or None, got {margin!r}")
        margin = info.early_margin
    # the model's decision horizon: its Decision counts what the trained model's decision counts
    decision_kwargs = dict(margin=margin, window=window, labels=labels, horizon=info.decision_horizon,
                           max_trials=max(16, len(trials) + 1) if trials else 1024,
                           reporter=reporter, realtime_hz=1000.0 if realtime else None)
    if merge_decision is None:
        merge_decision = network == "fused"
    if merge_decision and network != "fused":
        raise ValueError("merge_decision needs the fused network (netx's layers are separate processes)")

    if network == "fused" and merge_decision:
        net = DecidingNetwork(layers, limits=limits, trial_input=trial_port is not None,
                              decision=decision_kwargs)
        decision = net
    elif network == "fused":
        net = FusedNetwork(layers, limits=limits, trial_input=trial_port is not None)
    else:
        from lava_proprio.deploy.netx import load_network

        net = load_network(netx)
    if network == "fused" and trial_port is not None:
        trial_port.connect(net.trial_in)
    (source.spikes_out if encoder is None else encoder.s_out).connect(net.inp)
    if not merge_decision:
        decision = Decision(info.n_classes, trial_input=trial_port is not None, **decision_kwargs)
        net.out.connect(decision.s_in)
        if trial_port is not None:
            trial_port.connect(decision.trial_in)
    return DeployGraph(info=info, source=source, encoder=encoder, network=net,
                       decision=decision, spec=spec, n_steps=n_steps, trials=trials,
                       labels=labels, network_kind=network, unknown_classes=unknown)


def labels_as_classes(labels, label_names, class_names) -> tuple[np.ndarray, list[str]]:
    """A file's labels as the model's class indices, matched by name.

    A recording need not list its objects in the order (or the number) the training data did: a
    file label is the index of its name in ``label_names``, a decision the index of a class in
    ``class_names``. Returns the labels in the model's indices (-1 for a class the model does
    not know, so that trial is played but not scored) and those unknown names, in file order.
    """
    labels = np.asarray(labels, np.int64)
    index = {str(name): k for k, name in enumerate(class_names)}
    names = [str(n) for n in label_names]
    # the last entry, -1, is what an unlabelled trial (label -1) indexes
    as_class = np.array([index.get(n, -1) for n in names] + [-1], np.int64)
    unknown = [n for k, n in enumerate(names) if n not in index and np.any(labels == k)]
    return as_class[labels], unknown


def _spindle_encoder(info, spec, source, model_path, n_sensors, trial_port, window=None):
    """The PC's SpindleEncoder, fed by the source, with the model's calibration and settings."""
    from lava_proprio.encoding import SpindleEncoder

    calibration = info.calibration
    if spec.kind == "file" and calibration is None:
        calibration = source.calibration
    if calibration is None:
        raise ValueError(
            f"{model_path} records no sensor calibration, which a live stream needs; export it "
            "from a run whose dataset file is still present"
        )
    calibration = np.asarray(calibration, np.float64)
    if calibration.shape != (n_sensors, 2):
        raise ValueError(f"{model_path}: a calibration of shape {calibration.shape} for {n_sensors} sensors; "
                         f"expected ({n_sensors}, 2)")
    settings = encoder_settings(info)
    if info.time_cells:  # the network's clock: the Lava encoder appends it after the spindles
        settings["time_cells"] = dict(info.time_cells)
        if trial_port is None:
            settings["clock_window"] = window  # a live stream: the clock restarts with each Decision window
    encoder = SpindleEncoder(calibration=calibration, **settings)
    source.s_out.connect(encoder.a_in)
    if trial_port is not None:
        trial_port.connect(encoder.trial_in)
    return encoder
