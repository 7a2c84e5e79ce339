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

from ..kinematics.compiled import joint_trig, objective_rows
from .ga_kernels import (
    build_children,
    draw_children,
    reinsert_kept,
    stack_rows,
)
from .pcg64 import choice

__all__ = ["DRAW_SHARE", "run_generations", "sources"]

# The children the drawing thread does not evaluate: drawing a generation (about 21,000 doubles and
# 1,000 mutation steps for 168 x 60 genes) takes about as long as evaluating that share of its children.
DRAW_SHARE = 0.22


@numba.njit(cache=True, nogil=True)
def sources(population, parents, children, src):
    """src[i, k] = the row of population whose gene k has the bits of children[i, k]: its first parent
    (pair i for i < n_pairs: rows parents[2i], parents[2i + 1]; its twin: the other way round), else
    its second, else -1."""
    n_children, g = children.shape
    n_pairs = n_children // 2
    bits, child = population.view(np.int64), children.view(np.int64)
    for r in range(n_children):
        i = r if r < n_pairs else r - n_pairs
        a, b = parents[2 * i], parents[2 * i + 1]
        p, q = (a, b) if r < n_pairs else (b, a)
        for k in range(g):
            v = child[r, k]
            src[r, k] = p if v == bits[p, k] else (q if v == bits[q, k] else -1)


@numba.njit(cache=True, nogil=True)
def _part(t, split, q, points, c, w, src, pop_cos, pop_sin, cos_, sin_, f, s, draws, drawn):
    """Thread t's share of a generation: t = 0 evaluates children 0 to split - 1; t = 1 the others,
    then draws (drawn[2] > 0: the reinsertion's `choice`, drawn[3] > 0: the next generation's
    `draw_children`, its offset and count into drawn[0], drawn[1])."""
    n = q.shape[0]
    p0, p1 = (0, split) if t == 0 else (split, n)
    objective_rows(q, p0, p1, points, c, w, src, pop_cos, pop_sin, cos_, sin_, f)
    if t == 1:
        rates, code, perm, cross, alpha, uniforms, mask, where, step, kept, size = draws
        if drawn[2] > 0:
            picked = choice(s, size, kept.size)
            for i in range(kept.size):
                kept[i] = picked[i]
        if drawn[3] > 0:
            drawn[0], drawn[1] = draw_children(
                s, rates, code, perm, cross, alpha, uniforms, mask, where, step
            )


@numba.njit(cache=True, nogil=True, parallel=True)
def _both(split, q, points, c, w, src, pop_cos, pop_sin, cos_, sin_, f, s, draws, drawn):
    """`_part` 0 and 1 on two threads (a function of its own: `parallel` slows the code around it)."""
    for t in numba.prange(2):
        _part(t, split, q, points, c, w, src, pop_cos, pop_sin, cos_, sin_, f, s, draws, drawn)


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
    threads,
):
    """k generations from `population` (P, N 6) [rad] with its `fitness` (finite or inf) and `order`
    (stable_order(fitness)), all three updated in place, drawing from stream s; arguments as
    `ga_kernels.offspring` (code >= 4: bga) and `reinsert`, the objective's as
    `kinematics.compiled.objective_rows`. best (1,), best_x (N 6): the best so far, updated as `tell`
    does. threads: each generation's evaluation split over two threads (otherwise the same work in
    turn, the same results)."""
    size, g = population.shape
    keep, n_points = size - n_children, g // 6
    split = n_children - int(DRAW_SHARE * n_children)
    pop, fit, new_pop, new_fit = (
        population.copy(),
        fitness.copy(),
        np.empty_like(population),
        np.empty(size),
    )
    pop_cos, pop_sin = np.empty((size, g)), np.empty((size, g))
    joint_trig(pop.reshape(size, n_points, 6), c, pop_cos, pop_sin)
    new_cos, new_sin = np.empty((size, g)), np.empty((size, g))
    cos_, sin_ = np.empty((n_children, g)), np.empty((n_children, g))
    children, src, f = (
        np.empty((n_children, g)),
        np.empty((n_children, g), dtype=np.int64),
        np.empty(n_children),
    )
    perm, cross = np.empty(n_children, dtype=np.int64), np.empty(n_children // 2, dtype=np.bool_)
    alpha, uniforms = np.empty(n_children * g), np.empty(n_children * g)
    mask, where, step = (
        np.empty((n_children, g), dtype=np.bool_),
        np.empty(n_children * g, dtype=np.int64),
        np.empty(n_children * g),
    )
    kept = np.empty(keep, dtype=np.int64)
    draws = (rates, code, perm, cross, alpha, uniforms, mask, where, step, kept, size)
    drawn = np.zeros(4)
    drawn[0], drawn[1] = draw_children(
        s, rates, code, perm, cross, alpha, uniforms, mask, where, step
    )
    q = children.reshape(n_children, n_points, 6)
    ordered = order.copy()
    for gen in range(k):
        parents = build_children(
            pop,
            fit,
            ordered,
            cum,
            drawn[0],
            perm,
            cross,
            alpha,
            code,
            where,
            np.int64(drawn[1]),
            step,
            scale,
            lower,
            upper,
            children,
        )
        sources(pop, parents, children, src)
        drawn[2], drawn[3] = 0.0 if elitist else 1.0, 1.0 if gen + 1 < k else 0.0
        if threads:
            for t in numba.prange(2):
                _part(
                    t, split, q, points, c, w, src, pop_cos, pop_sin, cos_, sin_, f, s, draws, drawn
                )
        else:
            for t in range(2):
                _part(
                    t, split, q, points, c, w, src, pop_cos, pop_sin, cos_, sin_, f, s, draws, drawn
                )
        rows = ordered[:keep] if elitist else kept
        i, ordered = reinsert_kept(pop, fit, rows, children, f, new_pop, new_fit)
        stack_rows(pop_cos, rows, cos_, new_cos)
        stack_rows(pop_sin, rows, sin_, new_sin)
        if new_fit[keep + i] < best[0]:
            best[0] = new_fit[keep + i]
            for j in range(g):
                best_x[j] = children[i, j]
        pop, new_pop, fit, new_fit = new_pop, pop, new_fit, fit
        pop_cos, new_cos, pop_sin, new_sin = new_cos, pop_cos, new_sin, pop_sin
    for r in range(size):
        for j in range(g):
            population[r, j] = pop[r, j]
        fitness[r], order[r] = fit[r], ordered[r]
