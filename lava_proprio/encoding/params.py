"""Parameters of the muscle-spindle model (Mileusnic et al. 2006, Table 1).

Two frozen dataclasses: :class:`FibreParams` holds one intrafusal fibre's
row of Table 1; :class:`SpindleParams` holds the three fibres, the occlusion
factor and the numerics/conditioning settings of this implementation (sub-steps,
velocity filter, length range), which are not part of the published table.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from typing import Optional

import numpy as np

#: Fascicle length range (in L0) onto which each channel's calibration is mapped
#: (the seed paper maps the min/max sensor reading onto [0.95 L0, 1.08 L0]).
LENGTH_RANGE = (0.95, 1.08)


@dataclass(frozen=True)
class FibreParams:
    """One intrafusal fibre (bag1, bag2 or chain); units as in Table 1.

    Parameters
    ----------
    drive : {'dynamic', 'static'}
        Which fusimotor input activates the fibre (bag1: gamma_dynamic;
        bag2 and chain: gamma_static).
    freq : float
        Fusimotor frequency-to-activation constant (pps).
    p : float
        Power of the activation curve.
    tau : float or None
        Low-pass time constant of the activation (s); None = instantaneous
        (the chain fibre).
    k_sr, k_pr : float
        Sensory- and polar-region spring constants (FU/L0).
    m : float
        Intrafusal fibre mass (FU/(L0/s^2)).
    beta0 : float
        Passive damping (FU/(L0/s)).
    beta_gamma : float
        Fusimotor damping coefficient (beta1 for bag1, beta2 for bag2/chain).
    force_gamma : float
        Active force coefficient (Gamma1 for bag1, Gamma2 for bag2/chain; FU).
    c_l, c_s : float
        Force-velocity asymmetry when the polar region lengthens / shortens.
    r : float
        Fascicle length at which the polar force is zero (L0).
    a : float
        Power of the velocity dependence.
    l0_sr, l0_pr : float
        Rest lengths of the sensory and polar regions (L0).
    ln_sr, ln_pr : float
        Threshold lengths of the sensory and polar regions (L0).
    g_primary : float
        Gain of the fibre's contribution to the primary (Ia) afferent (pps/L0).
    g_secondary : float
        Gain of the fibre's contribution to the secondary (II) afferent
        (pps/L0); 0 for bag1, which has no secondary ending.
    x : float
        Fraction of the secondary ending on the sensory region.
    l_sec : float
        Secondary afferent rest length (L0).
    """

    drive: str
    freq: float
    p: float
    tau: Optional[float]
    k_sr: float = 10.4649
    k_pr: float = 0.15
    m: float = 0.0002
    beta0: float = 0.0822
    beta_gamma: float = 0.0
    force_gamma: float = 0.0
    c_l: float = 1.0
    c_s: float = 0.42
    r: float = 0.46
    a: float = 0.3
    l0_sr: float = 0.04
    l0_pr: float = 0.76
    ln_sr: float = 0.0423
    ln_pr: float = 0.89
    g_primary: float = 10000.0
    g_secondary: float = 0.0
    x: float = 0.7
    l_sec: float = 0.04

    def __post_init__(self) -> None:
        if self.drive not in ("dynamic", "static"):
            raise ValueError(f"FibreParams.drive must be 'dynamic' or 'static', got {self.drive!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("drive", "tau"):
                continue
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise ValueError(f"FibreParams.{f.name} must be a finite number, got {v!r}")
        if self.tau is not None and not (math.isfinite(self.tau) and self.tau > 0):
            raise ValueError(f"FibreParams.tau must be > 0 or None, got {self.tau!r}")
        for name in ("freq", "p", "k_sr", "m", "c_l", "c_s", "a", "l0_sr", "l0_pr"):
            if getattr(self, name) <= 0:
                raise ValueError(f"FibreParams.{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("k_pr", "g_primary", "g_secondary", "l_sec", "force_gamma"):
            if getattr(self, name) < 0:
                raise ValueError(f"FibreParams.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.a > 1:
            raise ValueError(f"FibreParams.a must be in (0, 1], got {self.a!r}")
        if not 0.0 <= self.x <= 1.0:
            raise ValueError(f"FibreParams.x must be in [0, 1], got {self.x!r}")
        # Damping must stay positive for any activation in [0, 1]: the implicit
        # tension update relies on it for a unique solution.
        if self.beta0 <= 0 or self.beta0 + self.beta_gamma <= 0:
            raise ValueError(
                f"FibreParams damping beta0 + beta_gamma * f must be > 0 for f in [0, 1], "
                f"got beta0={self.beta0!r}, beta_gamma={self.beta_gamma!r}")


def _bag1() -> FibreParams:
    return FibreParams(drive="dynamic", freq=60.0, p=2.0, tau=0.149, beta0=0.0605,
                       beta_gamma=0.2592, force_gamma=0.0289, g_primary=20000.0,
                       g_secondary=0.0)


def _bag2() -> FibreParams:
    return FibreParams(drive="static", freq=60.0, p=2.0, tau=0.205, beta0=0.0822,
                       beta_gamma=-0.046, force_gamma=0.0636, g_primary=10000.0,
                       g_secondary=7250.0)


def _chain() -> FibreParams:
    return FibreParams(drive="static", freq=90.0, p=2.0, tau=None, beta0=0.0822,
                       beta_gamma=-0.069, force_gamma=0.0954, g_primary=10000.0,
                       g_secondary=7250.0)


@dataclass(frozen=True)
class SpindleParams:
    """The spindle: three fibres (Table 1 defaults), occlusion and numerics.

    Parameters
    ----------
    bag1, bag2, chain : FibreParams
        Table 1 rows ("cat" values of Mileusnic et al. 2006).
    occlusion : float
        Partial occlusion factor S of the primary afferent (0.156).
    substeps : int
        Internal integration sub-steps per 1 ms step (implicit Euler); see
        docs/encoding.md for the convergence check.
    filter_tau : float
        Time constant (s) of each of the two cascaded first-order low-pass
        stages that smooth the length before velocity and acceleration are
        taken as differences; 0 disables the smoothing.
    length_range : tuple of float
        (min, max) fascicle length in L0 that a channel's calibration
        (min, max reading) is mapped onto; outside it lengths are clipped.
    """

    bag1: FibreParams = field(default_factory=_bag1)
    bag2: FibreParams = field(default_factory=_bag2)
    chain: FibreParams = field(default_factory=_chain)
    occlusion: float = 0.156
    substeps: int = 4
    filter_tau: float = 0.005
    length_range: tuple = LENGTH_RANGE

    def __post_init__(self) -> None:
        for name in ("bag1", "bag2", "chain"):
            if not isinstance(getattr(self, name), FibreParams):
                raise ValueError(f"SpindleParams.{name} must be a FibreParams")
        if self.bag1.drive != "dynamic" or self.bag2.drive != "static" or self.chain.drive != "static":
            raise ValueError("SpindleParams: bag1 must be driven by gamma_dynamic, "
                             "bag2 and chain by gamma_static")
        if self.bag2.tau is None:
            raise ValueError("SpindleParams.bag2.tau must be set (bag2 activation is low-pass)")
        if self.bag1.tau is None:
            raise ValueError("SpindleParams.bag1.tau must be set (bag1 activation is low-pass)")
        if not (isinstance(self.occlusion, (int, float)) and 0.0 <= self.occlusion <= 1.0):
            raise ValueError(f"SpindleParams.occlusion must be in [0, 1], got {self.occlusion!r}")
        if (not isinstance(self.substeps, (int, np.integer)) or isinstance(self.substeps, bool)
                or self.substeps < 1):
            raise ValueError(f"SpindleParams.substeps must be an int >= 1, got {self.substeps!r}")
        if not (isinstance(self.filter_tau, (int, float)) and math.isfinite(self.filter_tau)
                and self.filter_tau >= 0):
            raise ValueError(f"SpindleParams.filter_tau must be >= 0 (s), got {self.filter_tau!r}")
        lo_hi = tuple(self.length_range)
        if (len(lo_hi) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in lo_hi)
                or not 0 < lo_hi[0] < lo_hi[1]):
            raise ValueError(f"SpindleParams.length_range must be (min, max) with 0 < min < max, "
                             f"got {self.length_range!r}")
        object.__setattr__(self, "length_range", (float(lo_hi[0]), float(lo_hi[1])))

    @property
    def fibres(self) -> tuple:
        """(bag1, bag2, chain)."""
        return (self.bag1, self.bag2, self.chain)

    def to_dict(self) -> dict:
        """Plain nested dict (JSON-serialisable), e.g. for dataset provenance."""
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "SpindleParams":
        """Inverse of :meth:`to_dict`."""
        d = dict(d)
        for name in ("bag1", "bag2", "chain"):
            if name in d and isinstance(d[name], dict):
                d[name] = FibreParams(**d[name])
        if "length_range" in d:
            d["length_range"] = tuple(d["length_range"])
        return cls(**d)


# Column layout of the per-fibre parameter table handed to the compiled kernel.
FIBRE_COLUMNS = ("freq", "p", "k_sr", "k_pr", "m", "beta0", "beta_gamma", "force_gamma",
                 "c_l", "c_s", "r", "a", "l0_sr", "l0_pr", "ln_sr", "ln_pr", "g_primary",
                 "g_secondary", "x", "l_sec")


def fibre_table(params: SpindleParams) -> np.ndarray:
    """(3, len(FIBRE_COLUMNS)) float64 table of bag1, bag2, chain parameters."""
    return np.array([[float(getattr(f, c)) for c in FIBRE_COLUMNS] for f in params.fibres],
                    dtype=np.float64)
