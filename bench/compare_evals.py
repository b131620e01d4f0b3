"""One row per (evaluation, controller) from evaluations' summary.json: `python bench/compare_evals.py LABEL=DIR ...`.

Each DIR is an `i2sl evaluate` output directory; LABEL names its row (e.g. the override that made
it). A row pools the evaluation's cells of that controller: the cells meeting the bar, the flights
with a collision (the leader counted), with a separation and with a floor contact ("n/a" in an
evaluation made before the floor was counted), the worst cell's d_min and d_max
against the oracle's. Prints a markdown table; reads files only.
"""
import json
import sys
from pathlib import Path


def rows(label: str, path: Path) -> list[str]:
    d = json.loads((path / "summary.json").read_text())
    out = []
    by: dict[str, list[dict]] = {}
    for c in d["cells"]:
        by.setdefault(c["controller"], []).append(c)
    for ctrl, cells in by.items():
        if ctrl == "oracle":
            continue
        flights = sum(c["flights"] for c in cells)
        col = sum(c["collision_flights"] for c in cells)
        sep = sum(c["separation_flights"] for c in cells)
        floor = (f"{sum(c['floor_flights'] for c in cells)}/{flights}" if all("floor_flights" in c for c in cells)
                 else "n/a")
        met = sum(bool(c["meets_bar"]) for c in cells)
        dmin = [c["d_min_vs_oracle"] for c in cells]
        dmax = [c["d_max_vs_oracle"] for c in cells]
        out.append(f"| {label} | {ctrl} | {met}/{len(cells)} | {col}/{flights} | {sep}/{flights} | {floor} | "
                   f"{min(dmin):+.0%} … {max(dmin):+.0%} | {min(dmax):+.0%} … {max(dmax):+.0%} |")
    return out


def main() -> None:
    if len(sys.argv) < 2 or any("=" not in a for a in sys.argv[1:]):
        sys.exit("usage: python bench/compare_evals.py LABEL=EVAL_DIR [LABEL=EVAL_DIR ...]")
    print("| setting | controller | cells meeting the bar | flights with a collision | with a separation | "
          "with a floor contact | d_min vs oracle | d_max vs oracle |")
    print("|---|---|---|---|---|---|---|---|")
    for arg in sys.argv[1:]:
        label, _, path = arg.rpartition("=")
        if not (Path(path) / "summary.json").is_file():
            sys.exit(f"{path}: no summary.json (an `i2sl evaluate` output directory?)")
        print("\n".join(rows(label, Path(path))))


if __name__ == "__main__":
    main()
