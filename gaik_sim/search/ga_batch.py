"""Many generations of the GA with breeder-GA mutation on the compiled paper objective, in one call.

`run_generations` does what `GeneticAlgorithm.ask`, `PaperProblem.evaluate` and `tell` do, generation
after generation, with the same draws in the same order (`search.ga_kernels`), so the populations, the
best and the stream after the call are those of as many `step`s, bit for bit, whatever the number of
generations a call runs or the threads (tests/search/test_ga_batch.py). What it saves: the Python calls
and allocations of each generation, and idle cores: none of a generation's draws depends on fitness, so
the next generation's are drawn on one thread while both select, cross, mutate and evaluate their share
of the children.
"""

from __future__ import annotations

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from .. import kernel_cache  # noqa: F401 (stamps this module's cached kernels)
from ..kinematics.compiled import objective_rows
from .ga_kernels import (
    build_children,
    clean_into,
    draw_buffers,
    draw_children,
    keep_rows,
    stable_order,
)
from .pcg64 import choice

__all__ = ["run_generations"]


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
def _part(t, ga, objective, old, new, order, s, drawn, following, control, spent):
    """Thread t's share of a generation: t = 0 builds and evaluates children 0 to control[0] - 1,
    t = 1 the others, each in the new population (its rows past the kept ones), from the draws
    `drawn`; t = 0 with elitist reinsertion (control[1] = 0) keeps the best old rows, t = 1 otherwise
    draws the reinsertion's `choice` and keeps those; then t = 1 draws the next generation into
    `following` (control[2] > 0). The cycles it took into spent[t]."""
    start = _cycles()
    rates, cum, scale, lower, upper, code, kept = ga  # flat: numba's threads take no nested tuple
    c, points, w, f = objective
    pop, fit = old
    n, keep = f.size, kept.size
    children = new[0][keep:]  # built in place, past the kept rows
    split = np.int64(control[0])
    p0, p1 = (0, split) if t == 0 else (split, n)
    build_children(pop, fit, order, cum, drawn, code, (scale, lower, upper), children, p0, p1)
    objective_rows(children.reshape(n, -1, 6), p0, p1, points, c, w, f)
    if t == 0 and control[1] == 0:
        keep_rows(*old, order[:keep], *new)
    if t == 1:
        if control[1] > 0:
            picked = choice(s, order.size, keep)
            for i in range(keep):
                kept[i] = picked[i]
            keep_rows(*old, kept, *new)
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
    keep = size - n_children
    old, new = (population.copy(), fitness.copy()), (np.empty((size, g)), np.empty(size))
    f = np.empty(n_children)
    objective = (c, points, w, f)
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
        new_pop, new_fit = new
        i = keep + clean_into(f, new_fit[keep:])
        ordered = stable_order(new_fit)
        if new_fit[i] < best[0]:
            best[0] = new_fit[i]
            for j in range(g):
                best_x[j] = new_pop[i, j]
        old, new = new, old
        drawn, following = following, drawn
    for r in range(size):
        for j in range(g):
            population[r, j] = old[0][r, j]
        fitness[r], order[r] = old[1][r], ordered[r]
