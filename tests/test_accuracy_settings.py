"""The steady-state ladder's settings object (granpipe.accuracy.SteadyStateLadder)."""

import pytest

from granpipe.accuracy import SteadyStateLadder


def test_the_steady_state_ladder_settings_refuse_unknown_and_missing_names():
    good = dict(Gamma=19.0, N=5, phi=0.5, frequency_Hz=50.0, periods=60, transient_periods=30, replicas=2,
                contact_steps=[16], dt_s=[4e-8], verlet_replicas=1, verlet_periods=20, verlet_transient_periods=10,
                reference_contact_steps=64, seed=1, min_state_periods=10, bootstrap=10)
    settings = SteadyStateLadder.from_mapping(good)
    assert settings.contact_steps == (16,) and settings.base_scene().grains.N == 5
    with pytest.raises(ValueError, match="unknown bogus; missing seed"):
        SteadyStateLadder.from_mapping({**{k: v for k, v in good.items() if k != "seed"}, "bogus": 1})
