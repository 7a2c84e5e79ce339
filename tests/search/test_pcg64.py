"""search.pcg64 draws what numpy's Generator draws: the same numbers and the same state afterwards."""

import numpy as np
import pytest

from gaik_sim.search.pcg64 import (
    choice,
    fill_uniform,
    permutation,
    state_from,
    state_into,
    uint16_words,
)

SIZES = (0, 1, 2, 3, 7, 8, 9, 12, 13, 84, 167, 168, 1001, 10080)


def uniform(s, low, high, n):
    out = np.empty(n)
    fill_uniform(s, out, low, high - low)
    return out


# (name, numpy call, compiled twin) of each draw the GA makes
DRAWS = {
    "random": (lambda rng, n: rng.random(n), lambda s, n: uniform(s, 0.0, 1.0, n)),
    "uniform": (
        lambda rng, n: rng.uniform(-0.25, 1.25, n),
        lambda s, n: uniform(s, -0.25, 1.25, n),
    ),
    "uniform-odd": (
        lambda rng, n: rng.uniform(-0.3, 1 + 0.3, n),
        lambda s, n: uniform(s, -0.3, 1 + 0.3, n),
    ),
    "uint16": (
        lambda rng, n: rng.integers(0, 1 << 16, size=n, dtype=np.uint16),
        lambda s, n: uint16_words(s, n),
    ),
    "permutation": (lambda rng, n: rng.permutation(n), lambda s, n: permutation(s, n)),
    "choice": (
        lambda rng, n: rng.choice(n + 5, size=n, replace=False),
        lambda s, n: choice(s, n + 5, n),
    ),
}


@pytest.mark.parametrize("name", sorted(DRAWS))
def test_each_draw_equals_numpy_with_the_state_after(name):
    draw, twin = DRAWS[name]
    for seed in range(8):
        rng = np.random.default_rng(seed)
        s = state_from(rng.bit_generator)
        for n in SIZES:
            assert np.array_equal(draw(rng, n), twin(s, n)), (seed, n)
            assert np.array_equal(state_from(rng.bit_generator), s), (seed, n)


def test_interleaved_draws_equal_numpy():
    """Draws in random order and sizes, as the GA mixes them: odd uint16 counts and permutations leave
    a 32-bit half in has_uint32, which the next 32-bit draw (not a double) takes."""
    pick = np.random.default_rng(99)
    names = sorted(DRAWS)
    for seed in range(20):
        rng = np.random.default_rng(seed)
        s = state_from(rng.bit_generator)
        for _ in range(60):
            name = names[pick.integers(len(names))]
            n = int(pick.choice([0, 1, 2, 3, 5, 11, 64, 168, 500]))
            draw, twin = DRAWS[name]
            assert np.array_equal(draw(rng, n), twin(s, n)), (seed, name, n)
        state = rng.bit_generator.state
        assert np.array_equal(state_from(rng.bit_generator), s)
        other = np.random.default_rng(0)
        state_into(other.bit_generator, s)
        assert other.bit_generator.state == state


def test_choice_of_a_large_population_is_a_partial_shuffle():
    """numpy samples over 10000 items by a partial shuffle when k > n / 50, by Floyd's method below."""
    for n, k in ((12000, 1000), (12000, 100), (10001, 201), (20000, 20000)):
        rng = np.random.default_rng(n + k)
        s = state_from(rng.bit_generator)
        assert np.array_equal(rng.choice(n, size=k, replace=False), choice(s, n, k))
        assert np.array_equal(state_from(rng.bit_generator), s)


def test_state_round_trip_and_only_pcg64():
    rng = np.random.default_rng(5)
    rng.integers(0, 1 << 16, size=1, dtype=np.uint16)  # one 32-bit draw: has_uint32 = 1
    s = state_from(rng.bit_generator)
    assert s[4] == 1
    other = np.random.default_rng(6)
    state_into(other.bit_generator, s)
    assert other.bit_generator.state == rng.bit_generator.state
    with pytest.raises(ValueError, match="PCG64"):
        state_from(np.random.Generator(np.random.MT19937(0)).bit_generator)
