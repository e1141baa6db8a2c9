"""SpindleParams: the Table 1 defaults and their validation."""

import dataclasses

import pytest

from lava_proprio.encoding import FibreParams, SpindleParams

# Mileusnic et al. 2006, Table 1 (cat), per fibre: bag1, bag2, chain.
TABLE_1 = {
    "freq": (60, 60, 90), "p": (2, 2, 2), "tau": (0.149, 0.205, None),
    "k_sr": (10.4649,) * 3, "k_pr": (0.15,) * 3, "m": (0.0002,) * 3,
    "beta0": (0.0605, 0.0822, 0.0822), "beta_gamma": (0.2592, -0.046, -0.069),
    "force_gamma": (0.0289, 0.0636, 0.0954), "c_l": (1,) * 3, "c_s": (0.42,) * 3,
    "r": (0.46,) * 3, "a": (0.3,) * 3, "l0_sr": (0.04,) * 3, "l0_pr": (0.76,) * 3,
    "ln_sr": (0.0423,) * 3, "g_primary": (20000, 10000, 10000), "g_secondary": (0, 7250, 7250),
}


def test_defaults_are_table_1():
    p = SpindleParams()
    for name, values in TABLE_1.items():
        assert tuple(getattr(f, name) for f in p.fibres) == values, name
    for f in (p.bag2, p.chain):
        assert (f.ln_pr, f.x, f.l_sec) == (0.89, 0.7, 0.04)
    assert p.occlusion == 0.156
    assert p.length_range == (0.95, 1.08)
    assert (p.bag1.drive, p.bag2.drive, p.chain.drive) == ("dynamic", "static", "static")


def test_frozen_and_round_trips_through_dict():
    p = SpindleParams(substeps=3, filter_tau=0.01)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.substeps = 5
    assert SpindleParams.from_dict(p.to_dict()) == p


@pytest.mark.parametrize("kwargs, word", [
    (dict(substeps=0), "substeps"),
    (dict(substeps=1.5), "substeps"),
    (dict(filter_tau=-0.001), "filter_tau"),
    (dict(occlusion=1.5), "occlusion"),
    (dict(length_range=(1.08, 0.95)), "length_range"),
    (dict(length_range=(0.0, 1.0)), "length_range"),
])
def test_spindle_params_validated(kwargs, word):
    with pytest.raises(ValueError, match=word):
        SpindleParams(**kwargs)


@pytest.mark.parametrize("change, word", [
    (dict(tau=0.0), "tau"),
    (dict(k_sr=-1.0), "k_sr"),
    (dict(m=0.0), "m"),
    (dict(a=1.5), "a"),
    (dict(x=1.2), "x"),
    (dict(g_primary=float("nan")), "g_primary"),
    (dict(beta0=0.05, beta_gamma=-0.06), "damping"),
    (dict(drive="both"), "drive"),
])
def test_fibre_params_validated(change, word):
    with pytest.raises(ValueError, match=word):
        dataclasses.replace(SpindleParams().bag2, **change)


def test_fibre_roles_checked():
    with pytest.raises(ValueError, match="gamma_dynamic"):
        SpindleParams(bag1=SpindleParams().bag2)
    with pytest.raises(ValueError, match="must be a FibreParams"):
        SpindleParams(chain={"freq": 90})
    assert isinstance(SpindleParams().chain, FibreParams)
