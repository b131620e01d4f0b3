"""Per-controller totals of an evaluation: `python bench/eval_totals.py runs/real-twr/eval-iter2 [EVAL ...]`.

Reads each directory's `metrics.parquet` (one row per flight, `i2sl evaluate`) and prints, per
controller over all its cells: flights, bad flights (a collision, the leader counted, or a
separation), how many had each, and the median d_min and d_max over the flights.
"""
import sys
from pathlib import Path

import pandas as pd

dirs = [Path(a) for a in sys.argv[1:]]
if not dirs or not all((d / "metrics.parquet").is_file() for d in dirs):
    print("error: give evaluation directories holding metrics.parquet (i2sl evaluate out=DIR)", file=sys.stderr)
    sys.exit(2)
print("| evaluation | controller | flights | bad flights (collision / separation) | median d_min [m] | median d_max [m] |")
print("|---|---|---|---|---|---|")
for d in dirs:
    m = pd.read_parquet(d / "metrics.parquet")
    for name, g in m.groupby("controller", sort=False):
        col, sep = g.collisions > 0, g.separations > 0
        print(f"| {d.name} | {name} | {len(g)} | {int((col | sep).sum())} ({int(col.sum())} / {int(sep.sum())}) | "
              f"{g.d_min.median():.2f} | {g.d_max.median():.2f} |")
