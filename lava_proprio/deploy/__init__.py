"""Deployment: netx export, the Lava process graph and its checks.

* :func:`export_netx` (a training run's) / :func:`export_model` (a model in hand) /
  :func:`export_blocks` (bare blocks) - trained SNN -> netx HDF5 file
  with the metadata a graph needs (:func:`dataset_info`: a dataset's part of
  it); the file format is :mod:`~lava_proprio.deploy.netx_file`'s
  (:func:`read_netx`, :func:`read_model_info`, :func:`load_layers`);
* :class:`FusedNetwork` - one Process for all layers (bit-exact integer
  dynamics, fast on CPU); :func:`load_network` - netx's own processes (the
  path to Loihi), with the RF-IZ decay fix;
* :class:`Decision` - per-trial counts, current class and early flag;
  :class:`DecidingNetwork` - the fused network with the Decision in one process;
* :func:`build_graph` - source -> SpindleEncoder -> network -> Decision;
  :func:`history_table` - its finished trials as a table with named columns;
* :func:`verify` - torch model vs Lava graph on the same test trials.
"""

from lava_proprio.deploy.decision import DecisionState, decide_batch
from lava_proprio.deploy.export import dataset_info, export_blocks, export_model, export_netx
from lava_proprio.deploy.netx_file import (ModelInfo, NetxFile, load_layers, read_model_info,
                                           read_netx)
from lava_proprio.deploy.fixed_point import FixedPointNetwork, LayerSpec
from lava_proprio.deploy.report import history_table


def __getattr__(name):
    # Lava-dependent parts load on first use (importing lava takes a while).
    if name in ("FusedNetwork", "DecidingNetwork"):
        from lava_proprio.deploy import fused_network

        return getattr(fused_network, name)
    if name == "Decision":
        from lava_proprio.deploy.decision import Decision

        return Decision
    if name == "load_network":
        from lava_proprio.deploy.netx import load_network

        return load_network
    if name in ("build_graph", "parse_source", "DeployGraph"):
        from lava_proprio.deploy import graph

        return getattr(graph, name)
    if name == "verify":
        from lava_proprio.deploy.verify import verify

        return verify
    raise AttributeError(name)


__all__ = ["export_netx", "export_model", "export_blocks", "dataset_info", "read_model_info", "load_layers", "read_netx", "NetxFile",
           "ModelInfo",
           "FixedPointNetwork", "LayerSpec", "DecisionState", "decide_batch", "FusedNetwork",
           "Decision", "DecidingNetwork", "load_network", "build_graph", "parse_source", "DeployGraph", "verify",
           "history_table"]
