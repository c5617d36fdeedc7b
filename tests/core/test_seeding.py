"""child_seeds: repeatable child streams, the same as SeedSequence.spawn for a fresh seed."""

import numpy as np
import pytest

from probrob.core.seeding import as_generator, child_seeds


def _draws(seeds):
    return [np.random.default_rng(s).integers(1 << 62) for s in seeds]


def test_children_of_an_int_are_those_of_spawn():
    assert _draws(child_seeds(3, 4)) == _draws(np.random.SeedSequence(3).spawn(4))


def test_a_seed_sequence_gives_the_same_children_twice_and_is_not_advanced():
    root = np.random.SeedSequence(11)
    first, again = _draws(child_seeds(root, 3)), _draws(child_seeds(root, 3))
    assert first == again
    assert root.n_children_spawned == 0
    assert first == _draws(root.spawn(3))          # the children spawn would give first


def test_children_are_distinct_and_a_prefix_of_more_children():
    five = _draws(child_seeds(7, 5))
    assert len(set(five)) == 5
    assert _draws(child_seeds(7, 2)) == five[:2]
    assert _draws(child_seeds(np.int64(7), 2)) == five[:2]


def test_none_draws_fresh_entropy():
    assert _draws(child_seeds(None, 1)) != _draws(child_seeds(None, 1))


@pytest.mark.parametrize("seed", [-1, True, 1.5, "3", np.random.default_rng(0)])
def test_bad_seed_is_refused(seed):
    with pytest.raises(ValueError, match="seed"):
        child_seeds(seed, 2)


@pytest.mark.parametrize("n", [-1, 2.0, True])
def test_bad_count_is_refused(n):
    with pytest.raises(ValueError, match="n:"):
        child_seeds(0, n)


def test_as_generator_shares_a_generator_and_seeds_an_int():
    g = np.random.default_rng(0)
    assert as_generator(g) is g
    assert as_generator(5).integers(1000) == np.random.default_rng(5).integers(1000)
