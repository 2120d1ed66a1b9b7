import numpy as np

import fql
from fql.reference import train_reference
from fql.seeding import agent_generator
from fql.train import train_batch


def test_batched_trainer_equals_scalar_reference_on_the_same_draws():
    cfg = fql.FQLConfig(episodes=200)
    batched = train_batch(cfg, [0.2], [0]).q[0]
    ref = train_reference(cfg, 0.2, agent_generator(cfg.seed, 0.2, 0))
    assert np.abs(ref).max() > 0.1
    np.testing.assert_allclose(batched, ref, rtol=0, atol=1e-12)
