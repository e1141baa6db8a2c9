"""The spindle model against references that are not this code.

1. MyoGen's Mileusnic et al. (2006) spindle (someone else's Cython, RK4 at a 10 us step), run
   once by tests/reference/make_spindle_reference.py; its rates are stored with their provenance
   in tests/reference/spindle_myogen.json. Ramp-and-hold (with release) and 2 Hz sinusoidal
   stretches, five fusimotor drives, primary and secondary afferents.
2. The kernel's Newton solve against the same step solved to machine precision (the "within
   3e-5" claim of docs/encoding.md, now stated as 4e-5 with the measured 3.1e-5).

The tolerance (1 pps + 1 % of the reference rate, at every stored millisecond) sits above what is
measured (at most 0.37 pps, 0.2 % where rates exceed 10 pps) and far below the effect of a wrong
model: occlusion S = 0.5 instead of 0.156 moves Ia by 17-58 pps (checked below), and so would a
wrong gain, threshold length or time constant.
"""

from __future__ import annotations

import importlib.util
import inspect
import json
import re
from dataclasses import replace
from pathlib import Path

import numba
import numpy as np
import pytest

from lava_proprio.encoding import SpindleParams, kernel, spindle_rates

from encoding_profiles import grasp_lengths

REF_DIR = Path(__file__).resolve().parents[1] / "reference"
REFERENCE = json.loads((REF_DIR / "spindle_myogen.json").read_text())
ABS_TOL, REL_TOL = 1.0, 0.01  # pps, fraction of the reference rate


def _stimuli():
    spec = importlib.util.spec_from_file_location("make_spindle_reference",
                                                  REF_DIR / "make_spindle_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.STIMULI


STIMULI = _stimuli()
CASES = REFERENCE["cases"]
EVERY = REFERENCE["grid"]["stored_every_ms"]


def _rates(case, params):
    stim, duration = STIMULI[case["stimulus"]]
    length = stim(np.arange(int(round(duration * 1000))) * 1e-3)[0]
    ia, ii = spindle_rates(length, gamma_dynamic=case["gamma_dynamic"],
                           gamma_static=case["gamma_static"], params=params)
    return ia[::EVERY], ii[::EVERY]


def _excess(mine, ref):
    """How far past the tolerance the worst stored sample is (<= 0: within)."""
    return float(np.max(np.abs(mine - ref) - (ABS_TOL + REL_TOL * np.abs(ref))))


# The model as published: no input smoothing (that is this project's sensor conditioning).
MODEL = SpindleParams(filter_tau=0.0)


def test_reference_file_names_its_source():
    prov = REFERENCE["provenance"]
    assert prov["package"].startswith("myogen==")
    assert len(prov["wheel_sha256"]) == 64 and prov["commit"]
    assert prov["parameters"]["S"] == 0.156
    assert {c["stimulus"] for c in CASES} == {"ramp_hold", "sinusoid"}
    assert len({(c["gamma_dynamic"], c["gamma_static"]) for c in CASES}) >= 4


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c['stimulus']}-gd{c['gamma_dynamic']:g}"
                                                      f"-gs{c['gamma_static']:g}")
def test_rates_match_the_independent_implementation(case):
    ia, ii = _rates(case, MODEL)
    ref_ia, ref_ii = np.array(case["ia"]), np.array(case["ii"])
    assert ia.shape == ref_ia.shape
    assert _excess(ia, ref_ia) <= 0, f"Ia off the reference by {np.abs(ia - ref_ia).max():.2f} pps"
    assert _excess(ii, ref_ii) <= 0, f"II off the reference by {np.abs(ii - ref_ii).max():.2f} pps"


def test_the_reference_shows_the_known_behaviour():
    # What the comparison covers: a dynamic Ia burst on the ramp that grows with gamma_dynamic,
    # a static II that follows length and rises with gamma_static.
    by = {(c["stimulus"], c["gamma_dynamic"], c["gamma_static"]): c for c in CASES}
    peak = {gd: max(by["ramp_hold", gd, 0.0]["ia"]) for gd in (0.0, 70.0)}
    assert peak[70.0] > 1.8 * peak[0.0]
    hold = slice(1500 // EVERY, 1900 // EVERY)
    ii_rest, ii_gs = (np.mean(by["ramp_hold", 0.0, gs]["ii"][hold]) for gs in (0.0, 70.0))
    assert ii_gs > ii_rest + 10.0
    assert np.mean(by["ramp_hold", 0.0, 0.0]["ii"][hold]) > by["ramp_hold", 0.0, 0.0]["ii"][0] + 20


@pytest.mark.parametrize("wrong", [dict(occlusion=0.5),
                                   dict(bag1=replace(SpindleParams().bag1, g_primary=18000.0)),
                                   dict(chain=replace(SpindleParams().chain, freq=80.0))],
                         ids=["occlusion-0.5", "bag1-gain-18000", "chain-freq-80"])
def test_the_tolerance_catches_a_wrong_model(wrong):
    params = SpindleParams(filter_tau=0.0, **wrong)
    worst = max(max(_excess(a, np.array(c["ia"])), _excess(b, np.array(c["ii"])))
                for c in CASES for a, b in [_rates(c, params)])
    assert worst > 2.0


def test_more_substeps_approach_the_reference():
    # First-order convergence towards someone else's fine-step integration, not towards itself.
    rms = []
    for n in (1, 2, 4, 8):
        params = SpindleParams(filter_tau=0.0, substeps=n)
        err = [np.concatenate([a - c["ia"], b - c["ii"]]) for c in CASES for a, b in [_rates(c, params)]]
        rms.append(float(np.sqrt(np.mean(np.concatenate(err) ** 2))))
    assert all(a > 1.5 * b for a, b in zip(rms, rms[1:])), rms


# -- Newton solve ------------------------------------------------------------------------------

_EARLY_EXIT = re.compile(r"abs\(step\) <= [0-9.eE+-]+ \* abs\(w\)")


def _tight_kernel():
    """The kernel's own source with the Newton loop run to machine precision."""
    src = inspect.getsource(kernel._integrate)
    assert len(_EARLY_EXIT.findall(src)) == 1, "the Newton exit test moved; update this test"
    namespace = dict(vars(kernel))
    exec(compile(_EARLY_EXIT.sub("abs(step) <= 1e-15 * abs(w)", src), "<tight kernel>", "exec"),
         namespace)
    return numba.njit(namespace["_integrate"])


def test_newton_early_exit_is_within_4e_5_of_a_full_solve():
    params = SpindleParams()
    length = np.ascontiguousarray(np.concatenate([grasp_lengths(0), grasp_lengths(1)]))
    n = length.shape[0]
    args = kernel.kernel_args(params)
    alpha = kernel.filter_alpha(params, 1e-3)
    tight = _tight_kernel()
    worst = 0.0
    for gd in (0.0, 70.0, 140.0):
        g_dyn, g_stat = np.full((n, 1), gd), np.full((n, 1), 70.0)
        outs = []
        for fn in (None, tight):  # None: the package's compiled kernel
            state = kernel.steady_state(length[:, 0], g_dyn, g_stat, params)
            ia, ii = np.empty((n, 1, length.shape[1])), np.empty((n, 1, length.shape[1]))
            kernel.run(length, g_dyn, g_stat, kernel.SINGLE, state, args, 1e-3, alpha, ia, ii, kernel=fn)
            outs.append((ia, ii))
        for fast, full in zip(*outs):
            rel = np.abs(fast - full) / np.maximum(np.abs(full), 10.0)
            worst = max(worst, float(rel.max()))
    assert 0 < worst < 4e-5  # measured 3.1e-5; 0 would mean the two solves are the same
