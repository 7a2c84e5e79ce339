"""Compiled (numba) generation of the GA: selection, crossover, mutation and reinsertion, with their draws.

The draws come from `search.pcg64`, numpy's PCG64 stream reproduced in compiled code: each step takes
from the stream exactly what the numpy Generator calls of the former numpy GA took, in the same order,
so a seed gives the same populations bit for bit (tests/search/test_ga_kernels.py keeps that numpy GA as
the reference). One generation is two calls: `offspring` (ask) and `reinsert` (tell). Draw order:

  selection   random() (the SUS offset), permutation(children) (the parents' order)
  crossover   random(pairs) < crossover_rate; then intermediate: uniform(-d, 1 + d, (pairs, genes))
              twice; line: the same with (pairs, 1); uniform: random((pairs, genes)) once
  mutation    random((children, genes)) < mutation_rate; then bga: integers(0, 2**16, (4, n), uint16),
              random(n) (the signs); gaussian: normal(0, 1, n) (numpy's, drawn by the caller)
  reinsertion random only: choice(population, population - children, replace=False)
"""

from __future__ import annotations

import numba
import numpy as np

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)
from .pcg64 import choice, fill_uniform, next_double, permutation, uint16_words

__all__ = [
    "CROSSOVER_CODES",
    "blend_children",
    "build_children",
    "clean_fitness",
    "clean_into",
    "draw_buffers",
    "draw_children",
    "keep_rows",
    "mutate",
    "offspring",
    "reinsert",
    "select_parents",
    "stable_order",
    "sus_parents",
    "worst_first",
]

CROSSOVER_CODES = {"intermediate": 0, "line": 1, "uniform": 2}
_BGA_SCALE = 32768.0  # 2^15: a 16-bit word of Bernoulli(1/16) bits / 2^15 = sum_k a_k 2^-k


@numba.njit(cache=True, nogil=True)
def stable_order(keys):
    """np.argsort(keys, kind="stable"): indices by increasing key, equal keys (-0.0 == 0.0) by increasing
    index; no NaN in keys (numba's merge sort, the same indices)."""
    return np.argsort(keys, kind="mergesort")


@numba.njit(cache=True, nogil=True)
def worst_first(order, keys):
    """np.argsort(-keys, kind="stable") from order = np.argsort(keys, kind="stable"): the groups of equal
    keys from the largest down, each in increasing index."""
    n = order.size
    out = np.empty(n, dtype=np.int64)
    pos, hi = 0, n
    while hi > 0:
        lo = hi - 1
        while lo > 0 and keys[order[lo - 1]] == keys[order[hi - 1]]:
            lo -= 1
        for t in range(lo, hi):
            out[pos] = order[t]
            pos += 1
        hi = lo
    return out


@numba.njit(cache=True, nogil=True)
def sus_parents(fitness, order, cum, r, perm):
    """Stochastic universal sampling of perm.size parents on the linear-rank cumulative sums `cum` (worst
    first) at offset r in [0, 1), in the order `perm`: population indices. order = stable_order(fitness)."""
    size, n = fitness.size, perm.size
    worst = worst_first(order, fitness)
    step = cum[size - 1] / n
    picked = np.empty(n, dtype=np.int64)
    j = 0
    for i in range(n):
        pointer = (r + i) * step
        while j < size and cum[j] <= pointer:  # np.searchsorted(cum, pointer, side="right")
            j += 1
        picked[i] = worst[min(j, size - 1)]
    out = np.empty(n, dtype=np.int64)
    for t in range(n):
        out[t] = picked[perm[t]]
    return out


@numba.njit(cache=True, nogil=True)
def select_parents(fitness, order, cum, n, s):
    """`sus_parents` of n parents, drawing random() (the offset), then permutation(n) from stream s."""
    r = next_double(s)
    return sus_parents(fitness, order, cum, r, permutation(s, n))


@numba.njit(cache=True, nogil=True)
def blend_children(population, parents, cross, alpha1, alpha2, uniform, out, r0=0, r1=-1):
    """Children (2 n_pairs, g), into `out`, of the consecutive pairs of rows `parents` (2 n_pairs,) of
    `population`: where cross[i] (a crossed pair) c1 = a + alpha1 (b - a), c2 = b + alpha2 (a - b), or
    with `uniform` gene-wise swaps where alpha1 < 0.5; otherwise the parents. alpha arrays are
    (n_pairs, g) or (n_pairs, 1). Child i comes from pair i for i < n_pairs, child n_pairs + i is its twin.
    Only children r0 to r1 - 1 (r1 = -1: to the last)."""
    n_pairs, g = parents.size // 2, population.shape[1]
    per_gene = alpha1.shape[1] != 1
    for r in range(r0, 2 * n_pairs if r1 < 0 else r1):
        first = r < n_pairs
        i = r if first else r - n_pairs
        a, b = population[parents[2 * i]], population[parents[2 * i + 1]]
        p, q = (a, b) if first else (b, a)  # the child is p + alpha (q - p)
        alpha = alpha1 if first else alpha2
        child = out[r]
        if not cross[i]:
            for k in range(g):
                child[k] = p[k]
        elif uniform:
            for k in range(g):
                child[k] = p[k] if alpha1[i, k if per_gene else 0] < 0.5 else q[k]
        elif per_gene:
            for k in range(g):
                child[k] = p[k] + alpha[i, k] * (q[k] - p[k])
        else:
            for k in range(g):
                child[k] = p[k] + alpha[i, 0] * (q[k] - p[k])
    return out


@numba.njit(cache=True, fastmath=False, nogil=True)
def mutate(children, mask, step, scale, lower, upper):
    """children[mask] += step * scale[gene] in row-major order of the mask, then clip into [lower, upper]
    (in place; step holds one value per True of mask)."""
    n, g = children.shape
    m = 0
    for i in range(n):
        for k in range(g):
            x = children[i, k]
            if mask[i, k]:
                x = x + step[m] * scale[k]
                m += 1
            children[i, k] = min(max(x, lower[k]), upper[k])
    return children


@numba.njit(cache=True, nogil=True)
def _bga_steps(s, n, mutation_range):
    """n breeder-GA steps / domain: +-(AND of four 16-bit words) / 2^15 x mutation_range; the words
    drawn as integers(0, 2**16, (4, n), uint16), then random(n) for the signs (negative below 0.5)."""
    r = uint16_words(s, 4 * n)  # the rows of integers(0, 2**16, (4, n), dtype=np.uint16)
    signs = np.empty(n)
    fill_uniform(s, signs, 0.0, 1.0)
    step = np.empty(n)
    for m in range(n):
        delta = np.float64(r[m] & r[n + m] & r[2 * n + m] & r[3 * n + m]) / _BGA_SCALE
        step[m] = ((-1.0 if signs[m] < 0.5 else 1.0) * delta) * mutation_range
    return step


@numba.njit(cache=True, nogil=True)
def draw_buffers(n_children, g):
    """Room for one generation's `draw_children` draws: (perm, cross, alpha, uniforms, mask, where,
    step, offset and count)."""
    return (
        np.empty(n_children, dtype=np.int64),
        np.empty(n_children // 2, dtype=np.bool_),
        np.empty(n_children * g),
        np.empty(n_children * g),
        np.empty((n_children, g), dtype=np.bool_),
        np.empty(n_children * g, dtype=np.int64),
        np.empty(n_children * g),
        np.empty(2),
    )


@numba.njit(cache=True, nogil=True)
def draw_children(s, rates, code, drawn):
    """The draws of one generation's children from stream s, in the module's order, none depending on
    fitness, into drawn (`draw_buffers`): the parents' order into perm (n_children,), which pairs
    cross into cross (n_pairs,), the crossover factors into alpha (alpha1 then alpha2: 2 n_pairs
    columns; uniform: alpha1 only), the mutation mask into mask (n_children, g) and the flat indices
    of its Trues into where; with bga (code >= 4) their steps / domain into step; the SUS offset and
    the number of genes to mutate last. uniforms: scratch. rates, code: as `offspring`."""
    perm, cross, alpha, uniforms, mask, where, step, r_n = drawn
    n_children, g = mask.shape
    crossover, bga = code % 4, code >= 4
    r_n[0] = next_double(s)
    order = permutation(s, n_children)
    for i in range(n_children):
        perm[i] = order[i]
    n_pairs = n_children // 2
    u = np.empty(n_pairs)
    fill_uniform(s, u, 0.0, 1.0)
    for i in range(n_pairs):
        cross[i] = u[i] < rates[0]
    size = n_pairs * (1 if crossover == 1 else g)
    if crossover == 2:
        fill_uniform(s, alpha[:size], 0.0, 1.0)
    else:
        fill_uniform(s, alpha[:size], rates[1], rates[2])
        fill_uniform(s, alpha[size : 2 * size], rates[1], rates[2])
    fill_uniform(s, uniforms, 0.0, 1.0)
    flat = mask.reshape(-1)
    n = 0
    for i in range(uniforms.size):  # a branch: few genes mutate, it is predicted (3 x branch-free)
        hit = uniforms[i] < rates[3]
        flat[i] = hit
        if hit:
            where[n] = i
            n += 1
    if bga:
        steps = _bga_steps(s, n, rates[4])
        for m in range(n):
            step[m] = steps[m]
    r_n[1] = n


@numba.njit(cache=True, nogil=True)
def build_children(population, fitness, order, cum, drawn, code, bounds, children, r0=0, r1=-1):
    """The children of `draw_children`'s draws `drawn` into children (n_children, g): selected on
    fitness (order = stable_order(fitness)), crossed; with bga mutated and clipped into bounds =
    (scale, lower, upper). Only children r0 to r1 - 1 (r1 = -1: to the last)."""
    perm, cross, alpha, _, _, where, step, r_n = drawn
    scale, lower, upper = bounds
    n_children, g = children.shape
    r1 = n_children if r1 < 0 else r1
    crossover, bga, n = code % 4, code >= 4, np.int64(r_n[1])
    parents = sus_parents(fitness, order, cum, r_n[0], perm)
    n_pairs = n_children // 2
    columns = 1 if crossover == 1 else g
    size = n_pairs * columns
    alpha1 = alpha[:size].reshape(n_pairs, columns)
    alpha2 = alpha1 if crossover == 2 else alpha[size : 2 * size].reshape(n_pairs, columns)
    blend_children(population, parents, cross, alpha1, alpha2, crossover == 2, children, r0, r1)
    if bga:
        x = children.reshape(-1)
        m0, m1 = np.searchsorted(where[:n], r0 * g), np.searchsorted(where[:n], r1 * g)
        for m in range(m0, m1):  # `mutate`, in two passes
            x[where[m]] = x[where[m]] + step[m] * scale[where[m] % g]
        for i in range(r0, r1):
            child = children[i]
            for k in range(g):
                child[k] = min(max(child[k], lower[k]), upper[k])


@numba.njit(cache=True, nogil=True)
def offspring(
    population, fitness, order, cum, s, rates, scale, lower, upper, code, work, children, mask
):
    """One generation's children, into `children` (n_children, g), and its mutation mask, into `mask`,
    drawn from stream s; order = stable_order(fitness). rates = [crossover_rate, alpha low, alpha
    width, mutation_rate, mutation_range] (alpha = low + width u: uniform(-d, 1 + d)); code =
    CROSSOVER_CODES[crossover] + 4 bga. With bga the children are mutated and clipped into [lower,
    upper]; otherwise only crossed (the caller draws the gaussian steps and calls `mutate`). work: a
    buffer of n_children g floats. Returns the number of genes to mutate."""
    perm, cross, _, uniforms, _, where, step, r_n = draw_buffers(children.shape[0], mask.shape[1])
    drawn = (perm, cross, work, uniforms, mask, where, step, r_n)
    draw_children(s, rates, code, drawn)
    build_children(population, fitness, order, cum, drawn, code, (scale, lower, upper), children)
    return np.int64(r_n[1])


@numba.njit(cache=True, nogil=True)
def clean_into(f, out):
    """out[:] = f with every non-finite value as inf; the index of its first minimum."""
    best = 0
    for i in range(f.size):
        v = f[i]
        out[i] = v if np.isfinite(v) else np.inf
        if out[i] < out[best]:
            best = i
    return best


@numba.njit(cache=True, nogil=True)
def clean_fitness(f):
    """(f with every non-finite value as inf, the index of its first minimum, its stable_order)."""
    out = np.empty(f.size)
    best = clean_into(f, out)
    return out, best, stable_order(out)


@numba.njit(cache=True, nogil=True)
def keep_rows(population, fitness, kept, new_pop, new_fit):
    """The rows `kept` of population and fitness into the first kept.size rows of new_pop and new_fit."""
    for i in range(kept.size):
        r = kept[i]
        new_fit[i] = fitness[r]
        for j in range(population.shape[1]):
            new_pop[i, j] = population[r, j]


@numba.njit(cache=True, nogil=True)
def reinsert(population, fitness, order, x, f, s, elitist, new_pop, new_fit):
    """The next population and its fitness, into new_pop and new_fit: `population.shape[0] - x.shape[0]`
    old individuals, then the children x with fitness f (non-finite as inf). elitist: the best old ones
    (order = stable_order(fitness)); otherwise drawn as choice(population, keep, replace=False) from
    stream s. Returns (the index in x of the children's first best, stable_order(new_fit))."""
    size, k = population.shape[0], x.shape[0]
    keep = size - k
    kept = order[:keep] if elitist else choice(s, size, keep)
    keep_rows(population, fitness, kept, new_pop, new_fit)
    for i in range(k):
        for j in range(population.shape[1]):
            new_pop[keep + i, j] = x[i, j]
    best = clean_into(f, new_fit[keep:])
    return best, stable_order(new_fit)
