"""A sweep, run and plotted from Python: which single-joint faults does the
seed robot survive on the cabinet task? problems/cabinet_fault_sweep.toml
fails each of the 16 joints at t = 6 s, once braking (lock) and once going
limp (free): 32 runs. trident.run plays them (in parallel) and writes
sweep.csv; this script plots E2's worst position error per joint and mode.

    python examples/python/sweep_plot.py [OUT_DIR]     (default runs/cabinet_fault_sweep)

The plot (OUT_DIR/faults.png) needs matplotlib; without it the script
says so and prints the table only.
"""

import csv
import sys
from pathlib import Path

import trident

ROOT = Path(__file__).resolve().parents[2]


def main():
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("runs") / "cabinet_fault_sweep"
    done = trident.run(ROOT / "problems" / "cabinet_fault_sweep.toml", out=out)
    print(f"{done['cases']} cases: {done['ran']} ran, {done['skipped']} already complete; index {done['sweep_csv']}")
    rows = list(csv.DictReader(open(done["sweep_csv"], newline="")))
    joint, mode = "scenario.fault[0].joint", "scenario.fault[0].mode"
    error = "frames.E2.max_position_error"
    table = {}
    for r in rows:
        table.setdefault(r[joint], {})[r[mode]] = float(r[error])
    joints = sorted(table, key=lambda j: int(j[1:]))
    print(f"{'joint':>6} {'lock: E2 max m':>15} {'free: E2 max m':>15}")
    for j in joints:
        print(f"{j:>6} {table[j].get('lock', float('nan')):>15.3e} {table[j].get('free', float('nan')):>15.3e}")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no plot (pip install matplotlib to draw faults.png)")
        return
    fig, ax = plt.subplots(figsize=(9, 4))
    x = range(len(joints))
    for shift, m in ((-0.2, "lock"), (0.2, "free")):
        ax.bar([i + shift for i in x], [table[j].get(m, float("nan")) for j in joints], width=0.4, label=m)
    ax.set_yscale("log")
    ax.set_xticks(list(x), joints)
    ax.set_ylabel("E2 worst position error (m)")
    ax.set_title("Cabinet task, one joint failing at t = 6 s")
    ax.legend(title="fault")
    fig.tight_layout()
    fig.savefig(out / "faults.png", dpi=120)
    print(f"plot: {out / 'faults.png'}")


if __name__ == "__main__":
    main()
