"""Mode 1: the slip force at onset and its SE, with the F/T bias measured before and after."""
import numpy as np
import pytest

from core.noise import NoiseModel
from fgtip.preprocess.push import prepare_push
from fgtip.settings import EstimatorSettings
from fgtip.synth.dataset import synthesize, to_trial_set
from fgtip.synth.objects import OBJECTS

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("obj", ["box", "light_low", "monitor"])
def test_slip_force_interval_covers_the_truth(obj):
    z = []
    for seed in range(100):
        ds = synthesize(OBJECTS[obj], n_trials=1, seed=seed, noise=NoiseModel().scaled(stale_tare_force=0.02))
        ts = to_trial_set(ds)
        sl = prepare_push(ts.push, ts.meta, EstimatorSettings())
        z.append((sl.f_t - ds.truth["push"]["f_t"]) / sl.f_t_sd)
        assert sl.f_down == pytest.approx(ds.truth["push"]["f_down"], abs=0.02)
    z = np.array(z)
    assert 0.90 <= np.mean(np.abs(z) < 1.96) <= 0.99
    assert abs(z.mean()) < 0.3  # no bias from the force ramps or a stale tare
