"""Make tests/reference/spindle_myogen.json: the spindle model run by someone else's code.

The independent reference for ``lava_proprio.encoding`` is the Mileusnic et al. (2006)
spindle of MyoGen (NsquaredLab, Simpetru, Watanabe et al.; AGPL-3.0-or-later), a Cython
implementation written apart from this project: classical RK4 on (T, T') per fibre at a
fine fixed step, fusimotor activations by RK4, afferents per Eqs. 7-8 with occlusion.
Its code is NOT part of this repository; this script runs it once and stores its output.

Where it comes from
-------------------
- package: ``myogen==0.9.0`` on PyPI, wheel ``myogen-0.9.0-cp312-cp312-manylinux_2_17_x86_64.whl``
  (sha256 recorded in the output), licence AGPL-3.0-or-later (``LICENSE.md`` in the wheel);
- file: ``myogen/simulator/neuron/_cython/_spindle.pyx`` (class ``_Spindle__Cython``) and the
  C file Cython generated from it, ``_spindle.c``, shipped beside it in the wheel;
- upstream repository: https://github.com/NsquaredLab/MyoGen (same file in
  ``myogen/simulator/neuron/_cython/_spindle.pyx``; e.g. commit
  5c3e792dd36bbd5a017d2f8da7562cb1117074e5).

The wheel is for CPython 3.12; this script compiles the shipped ``_spindle.c`` for the running
interpreter (gcc, Python and numpy headers), so no Cython is needed.

Run (once; the output is committed, the tests never run MyoGen)::

    pip download myogen==0.9.0 --no-deps --only-binary=:all: --python-version 3.12 \
        --platform manylinux_2_17_x86_64 -d /tmp/myogen
    python tests/reference/make_spindle_reference.py /tmp/myogen/myogen-0.9.0-*.whl

Parameters: Table 1 of Mileusnic et al. (2006), "cat" gains (MyoGen's
``create_default_spindle_parameters(species="cat")`` values, with bag2's time constant under the
key the Cython class reads, ``tau2``). Each run starts in the model's equilibrium at the first
length (T from Eq. 6 with L' = L'' = T' = 0, activations at their targets, written into
MyoGen's state arrays), as lava_proprio does, because from zero tension the |u|^0.3 damping makes
the approach a slow power law. MyoGen gets the analytic L, L', L'' at every one of its steps;
its rates are sampled at every millisecond, where lava_proprio reports them.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from pathlib import Path

import numpy as np

OUT = Path(__file__).with_name("spindle_myogen.json")
MEMBER = "myogen/simulator/neuron/_cython/_spindle.c"
DT_MS = 0.01          # MyoGen's step (ms); at 0.02 ms no rate moves by more than 0.12 pps
STORE_EVERY_MS = 5    # stored sampling of the 1 ms grid

PARAMS = dict(
    fBag1=60, fBag2=60, fChain=90, P=2, G1=0.0289, G2=0.0636, G2Chain=0.0954,
    K_SR=10.4649, L0_SR=0.04, LN_SR=0.0423, K_PR=0.15, L0_PR=0.76, LN_PR=0.89, M=0.0002,
    b0Bag1=0.0605, b0Bag2=0.0822, b0Chain=0.0822, b1Bag1=0.2592, b2Bag2=-0.046, b2Chain=-0.069,
    a=0.3, C_L=1.0, C_S=0.42, R=0.46, X=0.7, Lsec=0.04, S=0.156, tau1=0.149, tau2=0.205,
    gBag1=20000, gBag2A1=10000, gChainA1=10000, gBag2A2=7250, gChainA2=7250)

#: (gamma_dynamic, gamma_static) pps
DRIVES = [(0.0, 0.0), (70.0, 0.0), (0.0, 70.0), (70.0, 70.0), (140.0, 140.0)]


def ramp_hold(t):
    """1.0 L0, smooth ramp to 1.08 L0 (0.4 s, peak 0.4 L0/s), hold, smooth release, hold."""
    def smooth_step(x):  # x - sin(2 pi x)/(2 pi): zero velocity and acceleration at both ends
        x = np.clip(x, 0.0, 1.0)
        return x - np.sin(2 * np.pi * x) / (2 * np.pi)

    def d1(x, dur):
        inside = (x > 0) & (x < 1)
        return np.where(inside, (1 - np.cos(2 * np.pi * x)) / dur, 0.0)

    def d2(x, dur):
        inside = (x > 0) & (x < 1)
        return np.where(inside, 2 * np.pi * np.sin(2 * np.pi * x) / dur ** 2, 0.0)

    up, down, dur, amp = 0.5, 2.0, 0.4, 0.08
    xu, xd = (t - up) / dur, (t - down) / dur
    length = 1.0 + amp * (smooth_step(xu) - smooth_step(xd))
    vel = amp * (d1(xu, dur) - d1(xd, dur))
    acc = amp * (d2(xu, dur) - d2(xd, dur))
    return length, vel, acc


def sinusoid(t):
    """0.5 s at 1.0 L0, then 1.0 + 0.015 (1 - cos(2 pi 2 Hz t')): 2 Hz between 1.0 and 1.03 L0."""
    tt = np.maximum(t - 0.5, 0.0)
    w = 2 * np.pi * 2.0
    on = t > 0.5
    length = 1.0 + 0.015 * (1 - np.cos(w * tt))
    vel = np.where(on, 0.015 * w * np.sin(w * tt), 0.0)
    acc = np.where(on, 0.015 * w * w * np.cos(w * tt), 0.0)
    return length, vel, acc


STIMULI = {"ramp_hold": (ramp_hold, 3.0), "sinusoid": (sinusoid, 2.5)}


def _load(wheel: Path, work: Path):
    with zipfile.ZipFile(wheel) as z:
        src = work / "_spindle.c"
        src.write_bytes(z.read(MEMBER))
    suffix = sysconfig.get_config_var("EXT_SUFFIX")
    lib = work / f"_spindle{suffix}"
    cmd = ["gcc", "-shared", "-fPIC", "-O2", f"-I{sysconfig.get_paths()['include']}",
           f"-I{np.get_include()}", str(src), "-o", str(lib)]
    subprocess.run(cmd, check=True, capture_output=True)
    spec = importlib.util.spec_from_file_location("myogen.simulator.neuron._cython._spindle", lib)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _equilibrium(length, gd, gs):
    """Eq. 6 at rest, written out from the paper's equations (not from lava_proprio)."""
    p = PARAMS

    def act(g, f):
        return g ** p["P"] / (g ** p["P"] + f ** p["P"])

    a1, a2, ac = act(gd, p["fBag1"]), act(gs, p["fBag2"]), act(gs, p["fChain"])
    gammas = (p["G1"] * a1, p["G2"] * a2, p["G2Chain"] * ac)
    tension = [(p["K_PR"] * (length - p["L0_SR"] - p["L0_PR"]) + g) / (1 + p["K_PR"] / p["K_SR"])
               for g in gammas]
    return (a1, a2, ac), tension


def run_one(mod, stimulus, duration_s, gd, gs):
    n_fine = int(round(duration_s * 1000 / DT_MS))
    per_ms = int(round(1.0 / DT_MS))
    sp = mod._Spindle__Cython(duration_s * 1000.0, DT_MS, dict(PARAMS))
    t = np.arange(n_fine) * DT_MS * 1e-3
    length, vel, acc = stimulus(t)
    (a1, a2, _), tension = _equilibrium(float(length[0]), gd, gs)
    np.asarray(sp.aBag1)[0] = a1
    np.asarray(sp.aBag2)[0] = a2
    for k in range(3):
        np.asarray(sp.T)[k, 0] = tension[k]
    ia = np.empty(n_fine)
    ii = np.empty(n_fine)
    for i in range(n_fine):
        ia[i], ii[i] = sp.integrate(float(length[i]), float(vel[i]), float(acc[i]), gd, gs)
    # Rate at each millisecond t_k = k ms (MyoGen's output at step i is the state at i*dt).
    return ia[::per_ms], ii[::per_ms]


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__)
    wheel = Path(argv[1])
    sha = hashlib.sha256(wheel.read_bytes()).hexdigest()
    with tempfile.TemporaryDirectory() as tmp:
        mod = _load(wheel, Path(tmp))
        cases = []
        for name, (stim, dur) in STIMULI.items():
            for gd, gs in DRIVES:
                ia, ii = run_one(mod, stim, dur, gd, gs)
                keep = slice(0, None, STORE_EVERY_MS)
                cases.append(dict(stimulus=name, gamma_dynamic=gd, gamma_static=gs,
                                  ia=[round(float(v), 4) for v in ia[keep]],
                                  ii=[round(float(v), 4) for v in ii[keep]]))
                print(f"{name:9s} gd={gd:5.1f} gs={gs:5.1f}  Ia {ia.min():6.1f}-{ia.max():6.1f} "
                      f"II {ii.min():6.1f}-{ii.max():6.1f} pps")
    doc = dict(
        provenance=dict(
            implementation="MyoGen _Spindle__Cython (Mileusnic et al. 2006), RK4",
            package="myogen==0.9.0 (PyPI)", wheel=wheel.name, wheel_sha256=sha,
            file="myogen/simulator/neuron/_cython/_spindle.pyx (compiled from the shipped _spindle.c)",
            repository="https://github.com/NsquaredLab/MyoGen",
            commit="5c3e792dd36bbd5a017d2f8da7562cb1117074e5",
            licence="AGPL-3.0-or-later (code not included here; only its output)",
            made_by="tests/reference/make_spindle_reference.py",
            step_ms=DT_MS, parameters=PARAMS),
        grid=dict(dt_s=1e-3, stored_every_ms=STORE_EVERY_MS,
                  note="rates at t = k * stored_every_ms ms; the stimulus is the function of "
                       "the same name in make_spindle_reference.py, sampled every 1 ms from t = 0"),
        cases=cases)
    OUT.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main(sys.argv)
