"""Equivalence of the deployed graph with the trained torch model.

The same test trials (``RUN_DIR/split.json``) go (a) through the batch
spindle encoder and the torch model, and (b) through the Lava graph
FileSource -> SpindleEncoder -> network -> Decision. Both sides count output
spikes over the whole trial and take the class with the most spikes.

No alignment is needed: SLAYER's blocks are trained with ``delay_shift=True``,
i.e. with the one-step delay per layer that Lava's Dense processes (and
Loihi) add, and the Decision counts exactly the steps during which the source
plays the trial, so step t of the torch output is step t of the trial in Lava.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from lava_proprio.deploy.fixed_point import settle_steps
from lava_proprio.errors import whole_number
from lava_proprio.models.decision import leading


@dataclass
class VerifyReport:
    trials: list[int]
    labels: np.ndarray
    torch_class: np.ndarray
    lava_class: np.ndarray
    torch_counts: np.ndarray
    lava_counts: np.ndarray
    correlation: np.ndarray          # per trial (nan where both are constant)
    steps_torch: np.ndarray
    steps_lava: np.ndarray
    encoder_match: np.ndarray | None = None  # batch encode == dataset spikes, per trial
    notes: list[str] = field(default_factory=list)
    info: object = None                      # the exported file's ModelInfo

    @property
    def agreement(self) -> float:
        return float(np.mean(self.torch_class == self.lava_class)) if len(self.trials) else 0.0

    @property
    def count_correlation(self) -> float:
        a, b = self.torch_counts.ravel(), self.lava_counts.ravel()
        if a.std() == 0 or b.std() == 0:
            return float(np.array_equal(a, b))
        return float(np.corrcoef(a, b)[0, 1])

    @property
    def exact_counts(self) -> float:
        return float(np.mean(np.all(self.torch_counts == self.lava_counts, axis=1)))


def _corr(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    if a.std() == 0 or b.std() == 0:
        return 1.0 if np.array_equal(a, b) else float("nan")
    return float(np.corrcoef(a, b)[0, 1])


def encode_trials(data, trials, info) -> list[np.ndarray]:
    """Batch-encode each trial alone, seeded by its own index (as the Lava encoder is)."""
    from lava_proprio.deploy.graph import encoder_settings
    from lava_proprio.encoding import encode

    kw = encoder_settings(info)
    cal = info.calibration if info.calibration is not None else data.calibration
    out = []
    for i in trials:
        n = int(data.lengths[i])
        raw = np.asarray(data.raw[i:i + 1, :, :n])
        spikes = encode(raw, data.sample_rate_hz, calibration=cal, trial_offset=int(i), **kw)
        out.append(np.asarray(spikes)[0].astype(bool))
    return out


def network_input(spikes: np.ndarray, info) -> np.ndarray:
    """The exported network's input for one trial's spindle spikes (channels, T): the spikes,
    then the network's time cells if it has any (what the Lava SpindleEncoder sends)."""
    clock = info.clock
    if clock is None:
        return np.asarray(spikes)
    return np.concatenate([np.asarray(spikes, bool), clock.spikes(np.asarray(spikes).shape[-1])], axis=0)


def torch_outputs(model, spikes_list, progress=False, accel=True) -> list[np.ndarray]:
    """Output spikes of the torch model per trial (lava_proprio.accel's kernels when on:
    bit-equal to SLAYER's, tests/deploy/test_deploy_fixed_point.py)."""
    import torch

    if accel:
        from lava_proprio import accel as accel_mod

        accel_mod.enable()

    outs = []
    it = spikes_list
    if progress:
        from tqdm import tqdm

        it = tqdm(spikes_list, desc="torch", unit="trial")
    model.eval()
    with torch.no_grad():
        for s in it:
            x = torch.as_tensor(s[None].astype(np.float32))
            outs.append(model(x)[0].cpu().numpy() > 0)
    return outs


def _check_run_dataset(run, idx, data, info) -> None:
    """The dataset must be the run's: its classes, and every test trial of the split in it."""
    from lava_proprio.errors import InputError

    used = run.read_split().get("dataset") or info.provenance.get("dataset")
    hint = f" (the run was trained on {used})" if used else ""
    if list(data.label_names) != list(info.class_names):
        raise InputError(f"classes {list(data.label_names)} are not the run's {list(info.class_names)}: verify "
                         f"needs the dataset the run was trained on{hint}", path=data.path)
    bad = [i for i in idx if not 0 <= i < data.n_trials]
    if bad:
        raise InputError(f"test trial {bad[0]} is out of range: {data.path} has {data.n_trials} trials{hint}",
                         path=run.split_path)


def verify(model_path, run_dir, data_path, trials: int | None = None, network: str = "fused",
           repeat: int | None = None, progress: bool = False, pause_ms: int | None = None,
           merge_decision: bool | None = None) -> VerifyReport:
    """Compare torch and Lava on the first ``trials`` test trials of a run.

    Parameters
    ----------
    model_path : path or NetxFile
        Exported netx file (read once, here).
    run_dir : path
        Training run (split.json, the torch model).
    data_path : path
        Dataset file with the raw trials.
    trials : int, optional
        How many test trials (default: all).
    network : {'fused', 'netx'}
        Which Lava network implementation to check.
    repeat : int, optional
        Repeat of the torch model (default: the one recorded at export).
    pause_ms : int, optional
        Pause between trials. Default 50 ms for the fused network (it resets
        at each trial); for netx's processes, which cannot be reset from the
        graph, the network's :func:`~lava_proprio.deploy.fixed_point.settle_steps`:
        after that many silent steps every integer state is exactly 0, whatever
        it was, so each trial starts from rest as in torch.
    """
    from lava_proprio.data import read_dataset
    from lava_proprio.deploy.graph import SourceSpec, build_graph
    from lava_proprio.deploy.netx_file import read_netx
    from lava_proprio.models import load_model, model_class_named
    from lava_proprio.training.run_dir import RunDir

    trials = None if trials is None else whole_number(trials, "--trials")  # before any file is read
    netx = read_netx(model_path)  # the one read of the file (netx's own Network aside)
    info = netx.info
    settle_note = None
    if pause_ms is None and network == "netx":
        pause_ms = settle_steps(netx.layers)
        if pause_ms is None:
            raise ValueError(f"{model_path}: a state of this network never decays to 0 (a decay of 0), so "
                             "netx's processes, which cannot be reset between trials, would carry each trial "
                             "into the next; give a pause (--pause-ms) or verify the fused network")
        settle_note = f"{pause_ms} ms pauses between trials: netx's neurons are all at rest after them"
    run = RunDir(run_dir)
    idx = run.test_indices()
    if trials is not None:
        idx = idx[:trials]
    if not idx:
        raise ValueError(f"{run_dir}/split.json: empty test split")
    data = read_dataset(data_path)
    run.check_dataset(data)  # the fingerprint training recorded (runs from before it: the checks below)
    layout = info.layout
    if data.n_channels != info.n_sensors:
        raise ValueError(f"{data_path}: {data.n_channels} sensor channels, the model expects "
                         f"{info.n_sensors}")
    if data.spikes is not None:  # the file's spikes are compared with the encoder's: same layout
        have = data.spike_layout
        if (have["afferents_per_sensor"], have["gamma_spread"]) != (layout["afferents_per_sensor"],
                                                                     list(layout["gamma_spread"])):
            raise ValueError(
                f"{data_path}: spikes of {have['n_sensors']} sensors x {have['afferents_per_sensor']} spindles "
                f"(gamma_spread {have['gamma_spread']}), but the model {model_path} was trained on "
                f"{layout['n_sensors']} sensors x {layout['afferents_per_sensor']} spindles "
                f"(gamma_spread {list(layout['gamma_spread'])}); verify with the dataset it was trained on")
    _check_run_dataset(run, idx, data, info)
    rep = int(info.provenance.get("repeat", 0)) if repeat is None else int(repeat)
    cls = model_class_named(info.model_class)
    pt, _ = run.find_model(rep, [cls.key] if cls is not None else ("hybrid", "cuba"))
    model = load_model(pt)

    spikes = encode_trials(data, idx, info)
    enc_match = None
    if data.spikes is not None:
        enc_match = np.array([
            s.shape[1] <= data.spikes.shape[2]
            and np.array_equal(s, np.asarray(data.spikes[i, :, : s.shape[1]], bool))
            for s, i in zip(spikes, idx)
        ])
    outs = torch_outputs(model, spikes, progress=progress)
    # counted up to the model's decision horizon (None: the whole trial), as the Lava Decision counts
    t_counts = np.stack([o[:, :info.decision_horizon].sum(axis=1) for o in outs]).astype(np.int64)
    t_class = leading(t_counts)[0]

    if pause_ms is None:
        pause_ms = 50
    graph = build_graph(netx, SourceSpec("file", str(data_path), list(idx)),
                        network=network, pause_ms=pause_ms, merge_decision=merge_decision)
    try:
        graph.run(progress=progress)
        res = graph.results()
    finally:
        graph.stop()
    hist, l_counts = res["history"], res["counts"]
    notes = [settle_note] if settle_note else []
    if len(hist) != len(idx) or not np.array_equal(hist[:, 0], idx):
        notes.append(f"the graph finished {len(hist)} trials, expected {len(idx)}")
        n = min(len(hist), len(idx))
        idx, hist, l_counts = idx[:n], hist[:n], l_counts[:n]
        t_counts, t_class, spikes = t_counts[:n], t_class[:n], spikes[:n]
    # the library's decision rule on both sides: the lowest index on ties, NO_CLASS without spikes
    l_class = leading(l_counts)[0]
    corr = np.array([_corr(a, b) for a, b in zip(t_counts, l_counts)])
    return VerifyReport(
        trials=list(idx), labels=np.asarray(data.labels)[idx], torch_class=t_class,
        lava_class=l_class, torch_counts=t_counts, lava_counts=l_counts, correlation=corr,
        steps_torch=np.array([s.shape[1] for s in spikes]), steps_lava=hist[:, 5],
        encoder_match=enc_match, notes=notes, info=info,
    )
