"""Many generations of the GA with breeder-GA mutation on the compiled paper objective, in one call.

`run_generations` does what `GeneticAlgorithm.ask`, `PaperProblem.evaluate` and `tell` do, generation
after generation, with the same draws in the same order (`search.ga_kernels`), so the populations, the
best and the stream after the call are those of as many `step`s, bit for bit, whatever the number of
generations a call runs (tests/search/test_ga_batch.py). What it saves:
  - the Python calls and allocations of each generation;
  - the sines and cosines of genes a child has unchanged from a parent (uncrossed pairs, unmutated
    genes, about a third of them): each individual carries its own (`kinematics.compiled.joint_trig`),
    taken over where a child's gene has the parent's bits;
  - idle cores: none of a generation's draws depends on fitness, so the next generation's are drawn
    on one thread while both evaluate the children (`DRAW_SHARE`).
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from ..kinematics.compiled import joint_trig, objective_rows
from .ga_kernels import build_children, clean_into, draw_buffers, draw_children, stable_order
from .pcg64 import choice

__all__ = ["run_generations", "sources"]


@intrinsic
def _cycles(typingctx):
    """The CPU's cycle counter (llvm.readcyclecounter): what each thread's share took."""

    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(
            builder.module, ir.FunctionType(ir.IntType(64), []), "llvm.readcyclecounter"
        )
        return builder.call(fn, [])

    return types.int64(), codegen


@numba.njit(cache=True, nogil=True)
def sources(population, parents, children, src, r0=0, r1=-1):
    """src[i, k] = the row of population whose gene k has the bits of children[i, k]: its first parent
    (pair i for i < n_pairs: rows parents[2i], parents[2i + 1]; its twin: the other way round), else
    its second, else -1. Only children r0 to r1 - 1 (r1 = -1: to the last)."""
    n_children, g = children.shape
    n_pairs = n_children // 2
    bits, child = population.view(np.int64), children.view(np.int64)
    for r in range(r0, n_children if r1 < 0 else r1):
        i = r if r < n_pairs else r - n_pairs
        a, b = parents[2 * i], parents[2 * i + 1]
        p, q = (a, b) if r < n_pairs else (b, a)
        for k in range(g):
            v = child[r, k]
            src[r, k] = p if v == bits[p, k] else (q if v == bits[q, k] else -1)


@numba.njit(cache=True, nogil=True)
def _keep(old, new, kept):
    """The rows `kept` of the old population, its fitness and sines into the first rows of the new."""
    (pop, fit, pop_cos, pop_sin), (new_pop, new_fit, new_cos, new_sin) = old, new
    g = pop.shape[1]
    for i in range(kept.size):
        r = kept[i]
        new_fit[i] = fit[r]
        for j in range(g):
            new_pop[i, j], new_cos[i, j], new_sin[i, j] = pop[r, j], pop_cos[r, j], pop_sin[r, j]


@numba.njit(cache=True, nogil=True)
def _part(t, ga, objective, old, new, order, s, drawn, following, control, spent):
    """Thread t's share of a generation: t = 0 builds and evaluates children 0 to control[0] - 1,
    t = 1 the others, each into the new population (its rows past the kept ones), from the draws
    `drawn`; t = 0 with elitist reinsertion (control[1] = 0) keeps the best old rows, t = 1 otherwise
    draws the reinsertion's `choice` and keeps those; then t = 1 draws the next generation into
    `following` (control[2] > 0). The cycles it took into spent[t]."""
    start = _cycles()
    rates, cum, scale, lower, upper, code, kept = ga  # flat: numba's threads take no nested tuple
    q, c, points, w, src, f = objective
    pop, fit, pop_cos, pop_sin = old
    new_pop, new_cos, new_sin = new[0], new[2], new[3]
    children = q.reshape(f.size, -1)
    n, g, keep = children.shape[0], children.shape[1], kept.size
    split = np.int64(control[0])
    p0, p1 = (0, split) if t == 0 else (split, n)
    parents = build_children(
        pop, fit, order, cum, drawn, code, (scale, lower, upper), children, p0, p1
    )
    sources(pop, parents, children, src, p0, p1)
    objective_rows(
        q, p0, p1, points, c, w, src, pop_cos, pop_sin, new_cos[keep:], new_sin[keep:], f
    )
    for p in range(p0, p1):
        for j in range(g):
            new_pop[keep + p, j] = children[p, j]
    if t == 0 and control[1] == 0:
        _keep(old, new, order[:keep])
    if t == 1:
        if control[1] > 0:
            picked = choice(s, order.size, keep)
            for i in range(keep):
                kept[i] = picked[i]
            _keep(old, new, kept)
        if control[2] > 0:
            draw_children(s, rates, code, following)
    spent[t] = _cycles() - start


@numba.njit(cache=True, nogil=True, parallel=True)
def _both(ga, objective, old, new, order, s, drawn, following, control, spent):
    """`_part` 0 and 1 on two threads (a function of its own: `parallel` slows the code around it)."""
    for t in numba.prange(2):
        _part(t, ga, objective, old, new, order, s, drawn, following, control, spent)


@numba.njit(cache=True, nogil=True)
def run_generations(
    population,
    fitness,
    order,
    cum,
    s,
    rates,
    scale,
    lower,
    upper,
    code,
    elitist,
    n_children,
    k,
    c,
    points,
    w,
    best,
    best_x,
    split,
    threads,
):
    """k generations from `population` (P, N 6) [rad] with its `fitness` (finite or inf) and `order`
    (stable_order(fitness)), all three updated in place, drawing from stream s; arguments as
    `ga_kernels.offspring` (code >= 4: bga) and `reinsert`, the objective's as
    `kinematics.compiled.objective_rows`. best (1,), best_x (N 6): the best so far, updated as `tell`
    does. threads: each generation on two threads, the first taking children 0 to split[0] - 1, the
    second the others and the draws (otherwise the same work in turn, the same results); split[0]
    moves by a child a generation towards the shares that take as long."""
    size, g = population.shape
    keep, n_points = size - n_children, g // 6
    old = (population.copy(), fitness.copy(), np.empty((size, g)), np.empty((size, g)))
    new = (np.empty((size, g)), np.empty(size), np.empty((size, g)), np.empty((size, g)))
    joint_trig(old[0].reshape(size, n_points, 6), c, old[2], old[3])
    f = np.empty(n_children)
    q = np.empty((n_children, n_points, 6))
    objective = (q, c, points, w, np.empty((n_children, g), dtype=np.int64), f)
    ga = (rates, cum, scale, lower, upper, code, np.empty(keep, dtype=np.int64))
    drawn, following = draw_buffers(n_children, g), draw_buffers(n_children, g)
    draw_children(s, rates, code, drawn)
    control, spent = np.empty(3), np.zeros(2, dtype=np.int64)
    control[1] = 0.0 if elitist else 1.0
    ordered = order.copy()
    for gen in range(k):
        control[0], control[2] = split[0], 1.0 if gen + 1 < k else 0.0
        if threads:
            _both(ga, objective, old, new, ordered, s, drawn, following, control, spent)
            split[0] = min(max(split[0] + (1 if spent[1] > spent[0] else -1), 0), n_children)
        else:
            for t in range(2):
                _part(t, ga, objective, old, new, ordered, s, drawn, following, control, spent)
        new_fit = new[1]
        i = clean_into(f, new_fit[keep:])
        ordered = stable_order(new_fit)
        if new_fit[keep + i] < best[0]:
            best[0] = new_fit[keep + i]
            for j in range(g):
                best_x[j] = q[i, j // 6, j % 6]
        old, new = new, old
        drawn, following = following, drawn
    for r in range(size):
        for j in range(g):
            population[r, j] = old[0][r, j]
        fitness[r], order[r] = old[1][r], ordered[r]
