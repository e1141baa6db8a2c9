"""``lava-proprio export RUN_DIR [--repeat K] --out model.net``."""

from __future__ import annotations


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="export a trained SNN as a netx HDF5 model for the Lava graph",
        description="Export RUN_DIR/<hybrid|cuba>/repeat_K (hybrid first) through lava-dl's "
                    "netx export, recording channel layout, class names, calibration and "
                    "encoder settings so `lava-proprio run` can build the graph from it alone.")
    p.add_argument("run_dir", metavar="RUN_DIR", help="training run directory")
    p.add_argument("--repeat", type=int, default=0, help="which repeat's model (default 0)")
    p.add_argument("--model", choices=["hybrid", "cuba"], default=None,
                   help="model key (default: hybrid if present, else cuba)")
    p.add_argument("--out", required=True, help="output .net file (written atomically)")
    p.set_defaults(func=run)


def run(args) -> int:
    from lava_proprio.deploy.export import export_netx
    from lava_proprio.deploy.netx_file import read_netx

    out = export_netx(args.run_dir, args.out, repeat=args.repeat, model_key=args.model)
    netx = read_netx(out)
    info, layers = netx.info, netx.layers
    def layer(L):  # a layer, and the axonal delays its inputs arrive with
        delays = "" if L.input_delay is None else f" (inputs delayed {L.input_delay.min()}-{L.input_delay.max()} steps)"
        return f"{L.n_out} {L.kind}{delays}"

    shape = " -> ".join([str(info.n_inputs)] + [layer(L) for L in layers])
    print(f"wrote {out}: {info.model_class} {shape}; classes: {', '.join(info.class_names)}")
    return 0
