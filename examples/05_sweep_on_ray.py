"""A small sweep on Ray's local cluster: two GA runs (time and energy) side by side.

A sweep is objectives x formulations x weight sets x seeds, one optimisation run per entry
(models/sweeps/example.toml is a file of the same shape, for `optimize-cycle --sweep`). Here the
table is built in Python, parsed by `parse_sweep` (the file's checks) and run by `run_sweep`, which
starts a local Ray instance with two CPUs, runs each entry as a Ray task and writes
`<out>/<entry>/best.json`, `result.json` and `<out>/summary.md` (here in a temporary folder).

    python examples/05_sweep_on_ray.py            # 2,000 generations per entry
    python examples/05_sweep_on_ray.py --quick    # 20 generations per entry
"""

import sys
import tempfile
from pathlib import Path

from gaik_sim.jobs.sweep import run_sweep
from gaik_sim.jobs.sweep_file import parse_sweep

GENERATIONS = 20 if "--quick" in sys.argv[1:] else 2000

sweep = parse_sweep(
    {
        "format": "gaik-sim/sweep@1",
        "objectives": ["time", "energy"],
        "formulations": ["paper"],
        "seeds": [0],
        "generations": GENERATIONS,
        "ga": {"population_size": 60},
    },
    source="05_sweep_on_ray.py",
)
print(f"{len(sweep.entries)} entries:", ", ".join(e.name for e in sweep.entries))

with tempfile.TemporaryDirectory(prefix="gaik-example-") as tmp:
    outcomes = run_sweep(sweep, Path(tmp) / "sweep", executor="ray", workers=2, progress=print)
    table = (Path(tmp) / "sweep" / "summary.md").read_text().splitlines()

for o in outcomes:
    r = o.result or {}
    print(
        f"{o.entry.name:<28} {o.status:<6} fitness {r.get('fitness', float('nan')):10.4g}  "
        f"T {r.get('T_s', float('nan')):.3f} s  E {r.get('E_Ws', float('nan')):,.0f} W*s  "
        f"D {r.get('D_tr_m', float('nan')):.3f} m"
    )
print(f"summary.md: a {len(table) - 2}-row table with columns {table[0]}")
