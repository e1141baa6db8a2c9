"""``lava-proprio run model.net --source file:DATA.h5[:TRIALS] | serial:URL [--realtime] [--encoding device]``."""

from __future__ import annotations

import argparse


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run", help="run an exported model in the Lava graph, printing live decisions",
        description="Build source -> SpindleEncoder -> network -> Decision from a model file and "
                    "run it under SimConfig(select_tag='fixed_pt'), printing the current class, "
                    "its confidence and the time since the trial started; for files also the "
                    "running accuracy.")
    p.add_argument("model", help="model file from `lava-proprio export`")
    p.add_argument("--source", required=True,
                   help="file:DATA.h5[:TRIALS] (e.g. file:data.h5:0-9,15; file:data.h5:test plays the "
                        "test trials of the run the model was exported from) or serial:URL "
                        "(any pyserial URL: /dev/ttyUSB0, socket://host:port, ...)")
    p.add_argument("--realtime", action="store_true",
                   help="pace steps at 1 kHz wall clock and report overruns (default: off; always on for serial)")
    p.add_argument("--network", choices=["fused", "netx"], default="fused",
                   help="fused: one process for all layers (real-time on a CPU); "
                        "netx: netx's per-layer processes (the path to Loihi 2) (default: fused)")
    p.add_argument("--margin", type=_margin, default="calibrated",
                   help="early decision when the leader is N spikes ahead; calibrated: the margin "
                        "calibrated on the training trials at export (none there: no early decisions); "
                        "off: no early decisions (default: calibrated)")
    p.add_argument("--every", type=int, default=250,
                   help="print the current decision every N ms of a trial, 0: only events (default: 250)")
    p.add_argument("--pause-ms", type=int, default=100,
                   help="pause between file trials, in ms (default: 100; netx's neurons are not reset between "
                        "trials: run prints how long they take to come to rest)")
    p.add_argument("--seconds", type=float, default=None,
                   help="how long to run (required for serial sources; default for files: all trials)")
    p.add_argument("--window-ms", type=int, default=None,
                   help="decision window for serial sources (default: the trained trial length)")
    p.add_argument("--encoding", choices=["pc", "device"], default="pc",
                   help="serial sources: pc: encode the board's readings with the SpindleEncoder; "
                        "device: the board encodes, its spikes ($LS lines) go straight into the network "
                        "(docs/hardware.md) (default: pc)")
    p.add_argument("--baudrate", type=int, default=None,
                   help="serial sources: UART baud rate (default: 921600, docs/hardware.md)")
    p.add_argument("--rate", type=float, default=None,
                   help="serial sources: the board's sample rate in Hz, checked at start-up "
                        "(default: the model's, else 350)")
    p.add_argument("--separate-decision", action="store_true",
                   help="fused network: run the Decision as its own Lava process instead of inside "
                        "the network's (slower on a CPU, same results)")
    p.set_defaults(func=run)


def _netx_pause_line(layers, pause_ms: int) -> str:
    """What a netx replay's pause between trials means: netx's neurons are never reset."""
    from lava_proprio.deploy.fixed_point import settle_steps

    settle = settle_steps(layers)
    if settle is not None and pause_ms >= settle:
        return f"netx: {pause_ms} ms pauses bring every neuron to rest between trials"
    need = f"--pause-ms {settle} brings them to rest" if settle is not None else "they never come to rest"
    return (f"netx: the neurons cannot be reset, so each trial starts from the last one's state after "
            f"{pause_ms} ms of decay ({need})")


def _margin(text: str):
    """``--margin``: a positive number of spikes, 'calibrated' or 'off' (None)."""
    if text in ("calibrated", "off"):
        return None if text == "off" else text
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive number of spikes, 'calibrated' or 'off', got {text!r}")
    return value


def _margin_line(margin, calibration: dict) -> str:
    if margin is None:
        return "early decisions: off"
    if margin != "calibrated":
        return f"early decisions: at a margin of {margin} spikes (given)"
    if calibration.get("margin") is None:
        why = ("no margin was as accurate as the final decision on the training trials"
               if calibration.get("calibrated_on") else "the model file holds no calibrated margin")
        return f"early decisions: off ({why})"
    c = calibration
    return (f"early decisions: at a margin of {c['margin']} spikes, calibrated on {c['trials']} "
            f"{c['calibrated_on']} (accuracy {c['early_accuracy']:.3f} deciding early on "
            f"{c['early_fraction']:.0%} of them, {c['final_accuracy']:.3f} at the trials' end)")


def _plays_test_trials(source: str) -> bool:
    return source.startswith("file:") and source.endswith(":test")


def with_test_trials(source: str, info, model) -> str:
    """``file:DATA.h5:test`` with the test trials of the model's training run (its split.json) listed."""
    from lava_proprio.training.run_dir import RunDir

    run_dir = (info.provenance or {}).get("run_dir")
    if not run_dir:
        raise ValueError(f"{model} records no training run (exported with export_blocks?): "
                         "list the trials instead of 'test'")
    from lava_proprio.data import read_dataset

    run = RunDir(run_dir)
    # the run's trial indices mean nothing in another dataset
    run.check_dataset(read_dataset(source[len("file:"): -len(":test")], spikes=False))
    return source[: -len("test")] + ",".join(str(i) for i in run.test_indices())


def run(args) -> int:
    import numpy as np

    from lava_proprio.deploy.netx_file import read_netx
    from lava_proprio.deploy.graph import build_graph, parse_source
    from lava_proprio.deploy.report import ConsoleReporter
    from lava_proprio.errors import positive_number

    netx = None
    if _plays_test_trials(args.source):
        netx = read_netx(args.model)
        args.source = with_test_trials(args.source, netx.info, args.model)
    spec = parse_source(args.source)  # a bad source fails before the model file is read
    if spec.kind == "serial" and args.seconds is None:
        raise ValueError("a serial source runs until stopped: give --seconds")
    if args.seconds is not None:
        args.seconds = positive_number(args.seconds, "--seconds")
    if args.every < 0:
        raise ValueError(f"--every must be 0 (only events) or a positive number of ms, got {args.every}")
    if spec.kind != "serial" and (args.encoding != "pc" or args.baudrate or args.rate):
        raise ValueError("--encoding, --baudrate and --rate are for serial:URL sources")
    netx = netx or read_netx(args.model)
    info = netx.info
    realtime = args.realtime or spec.kind == "serial"  # a live stream is read at 1 ms steps
    serial_kwargs = {}
    if spec.kind == "serial":
        serial_kwargs["rate_hz"] = float(args.rate or info.sample_rate_hz or 350.0)
        if args.baudrate:
            serial_kwargs["baudrate"] = args.baudrate
    reporter = ConsoleReporter(info.class_names, every=args.every)
    graph = build_graph(netx, spec, network=args.network, margin=args.margin,
                        pause_ms=args.pause_ms, realtime=realtime, reporter=reporter,
                        window_ms=args.window_ms, serial_kwargs=serial_kwargs, encoding=args.encoding,
                        merge_decision=None if args.network == "netx" else not args.separate_decision)
    n = graph.n_steps if args.seconds is None else int(round(args.seconds * 1000))
    print(f"running {args.model} ({args.network} network) on {args.source}: {n} steps"
          + (" paced at 1 kHz" if realtime else ""), flush=True)
    print(_margin_line(args.margin, info.decision), flush=True)
    if graph.unknown_classes:
        print(f"labels: {', '.join(graph.unknown_classes)} {'is' if len(graph.unknown_classes) == 1 else 'are'} "
              f"not among the model's classes ({', '.join(info.class_names)}): those trials play unscored",
              flush=True)
    if info.decision_horizon is not None:
        print(f"decision: the output spikes of each trial's first {info.decision_horizon} ms "
              f"(the model's decision horizon)", flush=True)
    if args.network == "netx" and spec.kind == "file":
        print(_netx_pause_line(netx.layers, args.pause_ms), flush=True)
    try:
        # a live source that fails (wrong kind of stream, slow link, disconnect) raises a SensorError
        # naming why (one line from the command line); Ctrl-C raises KeyboardInterrupt (exit 130)
        elapsed = graph.run(num_steps=n)
        res = graph.results()
    finally:
        graph.stop()  # also after a failure or a Ctrl-C: no process of the graph is left behind
    hist = res["history"]
    rate = n / elapsed if elapsed > 0 else float("inf")
    print(f"{n} steps in {elapsed:.2f} s: {rate:.0f} steps/s (real-time factor {rate / 1000:.2f}, "
          "including start-up)")
    if realtime:
        print(f"overruns: {int(res['status'][6])} of {n} steps finished after their 1 ms slot")
    labelled = hist[hist[:, 1] >= 0]
    if len(labelled):
        acc = float(np.mean(labelled[:, 2] == labelled[:, 1]))
        early = labelled[labelled[:, 3] >= 0]
        line = f"accuracy: {acc:.3f} over {len(labelled)} trials"
        if len(early):
            line += (f"; early decisions on {len(early)} trials, accuracy "
                     f"{np.mean(early[:, 3] == early[:, 1]):.3f}, median at "
                     f"{int(np.median(early[:, 4]))} ms")
        print(line)
    return 0
