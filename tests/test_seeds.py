"""One master seed determines every stream; matrices are stable and independent."""

import numpy as np
import pytest
import torch

from pgn.core.seeds import SeedPlan, generator


def test_matrices_are_deterministic_and_distinct():
    plan = SeedPlan(7, 3, 5)
    a, b = plan.matrix("direction"), SeedPlan(7, 3, 5).matrix("direction")
    assert a.shape == (3, 5) and np.array_equal(a, b)
    assert not np.array_equal(a, plan.matrix("step_search"))
    assert len(np.unique(a)) == 15 and (a >= 0).all()
    assert not np.array_equal(a, SeedPlan(8, 3, 5).matrix("direction"))


def test_longer_runs_keep_the_seeds_already_drawn():
    short, long = SeedPlan(7, 3, 5), SeedPlan(7, 4, 9)
    assert np.array_equal(short.per_experiment("problem"), long.per_experiment("problem")[:3])
    assert np.array_equal(short.matrix("direction"), long.matrix("direction")[:3, :5])


def test_generator_is_seeded_and_private():
    state = torch.random.get_rng_state()
    x = torch.rand(3, generator=generator(5))
    assert torch.equal(x, torch.rand(3, generator=generator(5)))
    assert torch.equal(state, torch.random.get_rng_state())


def test_bad_plans_are_named():
    with pytest.raises(ValueError, match="master must be >= 0, got -1"):
        SeedPlan(-1, 1, 1)
    with pytest.raises(ValueError, match="got 0 x 4"):
        SeedPlan(1, 0, 4)
