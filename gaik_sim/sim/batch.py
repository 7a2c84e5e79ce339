"""Many candidate cycles at once: `BatchSimulator` (the GA's and the report's simulated figures) and the
per-sample inverse dynamics behind it (`ReferenceSamples`); re-exported by `gaik_sim.sim.cycle`.

The inverse path spreads a population over worker processes, each running the whole path (ruckig,
sampling, Pinocchio, reductions) on its share: ruckig's and Pinocchio's Python calls hold the GIL
(measured: a Python thread makes no progress during `rneaInParallel`), so threads would only share one core.
"""

from __future__ import annotations

import hashlib
import logging
import math
import pickle
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from ..criteria.energy import MAX_ENERGY_INTERVAL_S, energy_interval_ok, sample_energy
from ..errors import InputError
from ..model.robot import Robot
from ..motion.jerk_limited import MotionBatch, plan_cycles
from ..parallel import pool
from ..parallel.executors import chunk_slices, concat_results
from ..parallel.pool import usable_cpus
from .dynamics import InverseDynamics
from .plant import FEEDFORWARD_INTERVAL_S, Plant, bad_steps, split_state

__all__ = ["BatchSimulator", "ReferenceSamples"]

_log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReferenceSamples:
    """Inverse dynamics along the ruckig references of P candidate cycles on the simulator's energy grid
    (`energy_interval_s`; by default the FEEDFORWARD_INTERVAL_S grid `simulate_cycle` integrates), candidate
    after candidate: candidate p's samples are
    offsets[p]:offsets[p + 1] (none for a candidate that could not be planned or leaves the ranges).

    ok (P,): within the joint ranges, planned, with finite dynamics; motion_time_s (P,) [s] (NaN where not ok);
    t_s (S,) cycle time [s]; dt_s (S,) weight [s] of each sample in the energy integrals (left Riemann,
    clipped to the motion's end); q_rad, qd_rad_s, qdd_rad_s2, torque_Nm (S, 6)."""

    ok: np.ndarray
    motion_time_s: np.ndarray
    offsets: np.ndarray
    t_s: np.ndarray
    dt_s: np.ndarray
    q_rad: np.ndarray
    qd_rad_s: np.ndarray
    qdd_rad_s2: np.ndarray
    torque_Nm: np.ndarray

    def per_candidate(self, x: np.ndarray, ufunc=np.add) -> np.ndarray:
        """`ufunc` reduced over each candidate's samples of x (S, ...) -> (P, ...), NaN where not ok."""
        out = np.full((self.ok.shape[0],) + x.shape[1:], np.nan)
        if self.ok.any():
            out[self.ok] = ufunc.reduceat(x, self.offsets[:-1][self.ok], axis=0)
        return out


class BatchSimulator:
    """Many candidate cycles at once, for the GA and the report. A candidate whose motion or simulation
    fails, or that leaves the joint ranges, scores NaN with ok = False; `evaluate` never raises for a
    bad candidate.

    mode "inverse" (default): energy and torque from inverse dynamics along each ruckig reference on
    a uniform grid of `energy_interval_s` [s] (default FEEDFORWARD_INTERVAL_S, at most
    MAX_ENERGY_INTERVAL_S), no forward run: the motions planned (`motion.jerk_limited.plan_cycles`) and
    sampled at once, the torques of all samples in one call of `sim.dynamics.InverseDynamics` (Pinocchio;
    equal to mj_inverse, whose Python loop is `simulate_cycle`'s reference), energies and peak torque in
    one compiled pass over the samples. A population of at least PARALLEL_MIN candidates is shared out
    over worker processes (`processes`, default `usable_cpus()`; one set per Python process, shared by
    all its simulators, see `start_workers`), each running that whole path on one core; smaller
    ones, those that come before the workers are ready, and `reference_samples` run here on
    `threads` OpenMP threads. Along the tracked (unsaturated) paper cycles this agrees with the 1 ms
    forward simulation's energy drawn to the tolerance printed by scripts/20_bench_simulation.py
    (about 0.1 %, which is the 1 ms forward run's own first-order time-step error: halving its step
    halves the gap, docs/simulation.md); the grid's own error grows with the square of the interval
    (0.005 % worst case at 10 ms, 0.09 % at 40 ms on the benchmark's 240 cycles). A ratio above 1
    flags a motion the drives cannot follow. `reference_samples`
    returns the per-sample torques and velocities themselves.
    mode "forward": the servo-tracked MuJoCo forward simulation at `timestep_s` (default 2 ms), rolled out
    over `threads` MjData in C (timestep_s <= MAX_TIMESTEP_S), `chunk` candidates per rollout.
    """

    MODES = ("inverse", "forward")
    INVERSE_CHUNK = 64  # candidates per dynamics call: bounds memory (about 1,800 samples each)
    PARALLEL_MIN = 16  # candidates: fewer are evaluated in this process (a worker's share would cost more to ship)
    PIECE = 32  # candidates per worker call: small enough to balance the workers on a busy machine

    def __init__(
        self,
        robot: Robot,
        *,
        timestep_s: float = 0.002,
        threads: int = 2,
        balancing: bool = True,
        mode: str = "inverse",
        chunk: int = 32,
        processes: int | None = None,
        energy_interval_s: float = FEEDFORWARD_INTERVAL_S,
    ):
        if mode not in self.MODES:
            raise InputError(f"mode={mode!r}, expected one of {', '.join(self.MODES)}")
        if not energy_interval_ok(energy_interval_s):
            raise InputError(
                f"energy_interval_s={energy_interval_s!r}, expected a number in "
                f"(0, {MAX_ENERGY_INTERVAL_S:g}] s"
            )
        self.energy_interval_s = float(energy_interval_s)
        self.robot = robot
        self.mode = mode
        self.plant = Plant(robot, timestep_s, balancing, threads=threads)
        self.dynamics = (
            InverseDynamics(self.plant.model, self.plant.xml, threads)
            if mode == "inverse"
            else None
        )
        self.chunk = max(1, int(chunk))
        self.processes = usable_cpus() if processes is None else max(1, int(processes))
        self._large_calls = 0
        self._worker_args = (robot, timestep_s, balancing, self.energy_interval_s)
        self._worker_key = hashlib.sha256(pickle.dumps(self._worker_args)).hexdigest()

    def start_workers(self, wait: bool = True) -> None:
        """Start this process's worker processes now, `processes` of them if none run yet (without this,
        a simulator's second evaluation of a large population starts them in the background: a one-off
        evaluation never waits for them); `wait` until they are ready."""
        if self.mode != "inverse" or self.processes < 2:
            return
        pool.start_workers(self.processes, wait)

    def close(self) -> None:
        """Stop this process's worker processes (shared by its simulators: the next large evaluations
        start them again)."""
        pool.stop_workers()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    @staticmethod
    def _joints(joints_rad: np.ndarray) -> np.ndarray:
        q = np.asarray(joints_rad, dtype=float)
        if q.ndim != 3 or q.shape[-1] != 6 or q.shape[1] < 2:
            raise ValueError(f"joints_rad.shape={q.shape}, expected (P, N >= 2, 6)")
        return q

    def evaluate(self, joints_rad: np.ndarray) -> dict[str, np.ndarray]:
        """Figures of P cycles `joints_rad` [rad], (P, N, 6), as (P,) arrays: energy_drawn_Ws,
        energy_net_Ws, motion_time_s (ruckig), peak_torque_ratio (max |tau| / limit), ok (bool)."""
        return self.submit(joints_rad)()

    def submit(self, joints_rad: np.ndarray) -> Callable[[], dict[str, np.ndarray]]:
        """`evaluate` started now, its result waited for by the function returned: a population the
        worker processes take (inverse mode, at least PARALLEL_MIN candidates, workers ready) is sent
        to them at once, so this process can prepare the next while they work; any other is evaluated
        when the function is called. The same numbers as `evaluate`."""
        q = self._joints(joints_rad)
        if self.mode == "inverse":
            if self.processes > 1 and q.shape[0] >= self.PARALLEL_MIN:
                self._large_calls += 1
                if self._large_calls >= 2:
                    self.start_workers(wait=False)
                if pool.workers_ready():
                    futures = self._submit_to_workers(q)
                    if futures is not None:
                        return lambda: self._gather(futures, q)
            return lambda: self._inverse(q)
        return lambda: self._forward_all(q)

    def _forward_all(self, q: np.ndarray) -> dict[str, np.ndarray]:
        out = self._empty(q.shape[0])
        motions = plan_cycles(self.robot, q)
        keys = np.flatnonzero(motions.ok & self._in_range(q)).tolist()
        for lo in range(0, len(keys), self.chunk):
            self._forward(out, q, motions, keys[lo : lo + self.chunk])
        return out

    def _inverse(self, q: np.ndarray) -> dict[str, np.ndarray]:
        parts = [
            self._reduce(self.reference_samples(q[lo : lo + self.INVERSE_CHUNK]))
            for lo in range(0, q.shape[0], self.INVERSE_CHUNK)
        ]
        return concat_results(parts) if parts else self._empty(0)

    def _submit_to_workers(self, q: np.ndarray) -> list | None:
        """`_inverse` sent to the started worker processes (one Pinocchio thread each) in pieces of about
        PIECE candidates: their futures, None if the pool is broken."""
        pieces = chunk_slices(q.shape[0], max(pool.pool_size(), math.ceil(q.shape[0] / self.PIECE)))
        try:
            return [
                pool.submit(_evaluate_in_worker, self._worker_key, self._worker_args, q[s])
                for s in pieces
            ]
        except BrokenProcessPool as exc:
            self._worker_died(exc)
            return None

    def _gather(self, futures: list, q: np.ndarray) -> dict[str, np.ndarray]:
        """The workers' results; if a worker died or could not start, `_inverse` here (the workers restart
        in the background at the next large evaluation)."""
        try:
            return concat_results([f.result() for f in futures])
        except BrokenProcessPool as exc:
            self._worker_died(exc)
            return self._inverse(q)

    @staticmethod
    def _worker_died(exc: BaseException) -> None:
        _log.warning("a batch worker process died (%s); evaluating in this process", exc)
        pool.stop_workers(wait=False)

    def reference_samples(self, joints_rad: np.ndarray) -> ReferenceSamples:
        """Per-sample inverse dynamics of P cycles `joints_rad` [rad], (P, N, 6), along their references."""
        if self.dynamics is None:
            raise InputError("reference_samples needs mode='inverse'")
        q = self._joints(joints_rad)
        motions = plan_cycles(self.robot, q)
        planned = np.flatnonzero(motions.ok & self._in_range(q))
        h = self.energy_interval_s
        cand, t, offs = motions.grid(h, planned)
        qs, qd, qdd, _ = motions.sample(cand, t)
        tau = self.dynamics.torque(qs, qd, qdd)
        # criteria.energy.grid_weights per candidate: the next grid time (the last one's + the
        # interval), clipped to the end.
        end = motions.duration_s[cand]
        nxt = np.empty_like(t)
        nxt[:-1] = t[1:]
        last = offs[1:] - 1
        nxt[last] = t[last] + h
        dt = np.minimum(nxt, end) - np.minimum(t, end)
        offsets = np.zeros(q.shape[0] + 1, dtype=np.intp)
        offsets[planned + 1] = np.diff(offs)
        offsets = np.cumsum(offsets)
        ok = np.zeros(q.shape[0], dtype=bool)
        # qd is a polynomial in finite knots of a motion within the joint ranges: only tau can be non-finite
        ok[planned] = sample_energy(tau, qd, dt, offs, self.plant.limit_Nm)[3]
        return ReferenceSamples(
            ok=ok,
            motion_time_s=np.where(ok, motions.duration_s, np.nan),
            offsets=offsets,
            t_s=t,
            dt_s=dt,
            q_rad=qs,
            qd_rad_s=qd,
            qdd_rad_s2=qdd,
            torque_Nm=tau,
        )

    def _reduce(self, ref: ReferenceSamples) -> dict[str, np.ndarray]:
        drawn, net, peak, _ = sample_energy(
            ref.torque_Nm, ref.qd_rad_s, ref.dt_s, ref.offsets, self.plant.limit_Nm
        )
        out = {
            "energy_drawn_Ws": drawn,
            "energy_net_Ws": net,
            "motion_time_s": ref.motion_time_s.copy(),
            "peak_torque_ratio": peak,
        }
        for v in out.values():
            v[~ref.ok] = np.nan
        out["ok"] = ref.ok.copy()
        return out

    def _in_range(self, q: np.ndarray) -> np.ndarray:
        """(P,) bool: every configuration within the joint ranges (no joint-limit forces along the path)."""
        return np.all((q >= self.robot.lower_rad) & (q <= self.robot.upper_rad), axis=(1, 2))

    @staticmethod
    def _empty(P: int) -> dict[str, np.ndarray]:
        out = {
            k: np.full(P, np.nan)
            for k in ("energy_drawn_Ws", "energy_net_Ws", "motion_time_s", "peak_torque_ratio")
        }
        out["ok"] = np.zeros(P, dtype=bool)
        return out

    def _forward(self, out: dict, q: np.ndarray, motions: MotionBatch, keys: list[int]) -> None:
        plant = self.plant
        steps = {p: plant.n_steps(float(motions.duration_s[p])) for p in keys}
        nmax = max(steps.values())
        ctrl = np.empty((len(keys), nmax, 12))
        initial = np.empty((len(keys), plant.nstate))
        for b, p in enumerate(keys):
            ctrl[b] = plant.controls(motions.motion(p), nmax)[0]
            initial[b] = plant.initial_state(q[p, 0])
        states, sensors, _ = plant.run(initial, ctrl)
        for b, p in enumerate(keys):
            n = steps[p]
            if bad_steps(states[b, :n], sensors[b, :n], ctrl[b, :n]).any():
                continue
            _, qvel, _ = split_state(initial[b], states[b, :n])
            tau = sensors[b, :n, :6]
            if not (np.isfinite(tau).all() and np.isfinite(qvel).all()):
                continue
            drawn, net, peak, _ = sample_energy(
                tau, qvel, np.full(n, plant.dt), np.array([0, n]), plant.limit_Nm
            )
            out["energy_drawn_Ws"][p], out["energy_net_Ws"][p] = drawn[0], net[0]
            out["motion_time_s"][p] = motions.duration_s[p]
            out["peak_torque_ratio"][p] = peak[0]
            out["ok"][p] = True


# in a worker: simulator per (robot, timestep, balancing)
_WORKER_SIMULATORS: OrderedDict = OrderedDict()
_WORKER_SIMULATORS_MAX = (
    64  # parameter sets of an uncertainty study fit; older ones are rebuilt on demand
)


def _evaluate_in_worker(key: str, args: tuple, q: np.ndarray) -> dict[str, np.ndarray]:
    sim = _WORKER_SIMULATORS.pop(key, None)
    if sim is None:
        robot, timestep_s, balancing, interval_s = args
        sim = BatchSimulator(
            robot,
            timestep_s=timestep_s,
            threads=1,
            balancing=balancing,
            processes=1,
            energy_interval_s=interval_s,
        )
        if len(_WORKER_SIMULATORS) >= _WORKER_SIMULATORS_MAX:
            _WORKER_SIMULATORS.popitem(last=False)
    _WORKER_SIMULATORS[key] = sim  # most recently used last
    return sim._inverse(q)
