"""How well a learned model follows the expert on each axis: `python bench/axis_fit.py LABEL=RUN/models/iterI ...`.

For each model directory (``model.safetensors`` and its ``train.json``, which names the aggregated
dataset it was trained on), on 60,000 rows of that dataset drawn with a fixed generator:

- the model's F1, F2 and their sum against the expert's labels, per axis (x, y, z): R^2 (1 - MSE /
  the label's variance; below 0 the model does worse than a constant) and the correlation;
- the closed loop: on the rows its own iteration's collection flew by the learner (``executed_by``
  learner, more than 1 s after the release), the command the flying model gave (``action``: the
  previous iteration's model) against the label, the correlation per axis.

Prints a markdown table; reads files only (torch for the forward pass).
"""
import json
import sys
from pathlib import Path

import numpy as np
import torch

from i2sl.data.reading import open_version
from i2sl.policy.checkpoint import load_checkpoint
from i2sl.policy.windows import window_index
from i2sl.workflow.training.train import load_training_data

ROWS = 60_000


def r2(y: np.ndarray, p: np.ndarray) -> float:
    return float(1.0 - ((y - p) ** 2).mean() / max(float(y.var()), 1e-12))


def corr(y: np.ndarray, p: np.ndarray) -> float:
    return float(np.corrcoef(y, p)[0, 1]) if y.std() > 0 and p.std() > 0 else float("nan")


def model_rows(label: str, models: Path) -> list[str]:
    meta = json.loads((models / "train.json").read_text())
    dataset = Path(meta["dataset"])
    data, _ = load_training_data(dataset)
    net, _, _ = load_checkpoint(models / "model.safetensors")
    widx = window_index(data.iteration, data.episode, data.agent, data.step, net.layout.history)
    rows = np.sort(np.random.default_rng(0).choice(len(data), min(ROWS, len(data)), replace=False))
    w = widx[rows]
    lead = torch.from_numpy(data.leader[w].astype(np.float32))  # (B, H, C)
    nb = torch.from_numpy(data.neighbours[w].transpose(0, 2, 1, 3).astype(np.float32))  # (B, K, H, C)
    with torch.no_grad():
        mig, rey = (t.numpy() for t in net(lead, nb))
    ym, yr = data.label_migration[rows], data.label_reynolds[rows]
    out = []
    for head, p, y in (("F1", mig, ym), ("F2", rey, yr), ("F1 + F2", mig + rey, ym + yr)):
        cells = " | ".join(f"{r2(y[:, i], p[:, i]):+.2f} | {corr(y[:, i], p[:, i]):+.2f}" for i in range(3))
        out.append(f"| {label} | {head} | {cells} |")
    # the closed loop of the iteration's own collection
    it = int(meta["iteration"])
    samples = open_version(dataset).read_table("samples", columns=["iteration", "t", "label_command", "action",
                                                                    "executed_by"]).to_pandas()
    s = samples[(samples.iteration == it) & (samples.executed_by == "learner") & (samples.t > 6.0)]
    if len(s):
        lab, act = np.stack(s.label_command.values), np.stack(s.action.values)
        cells = " | ".join(f"| {corr(lab[:, i], act[:, i]):+.2f}" for i in range(3))
        out.append(f"| {label} | flown (iteration {it}'s collection) | {cells} |")
    return out


def main() -> None:
    if len(sys.argv) < 2 or any("=" not in a for a in sys.argv[1:]):
        sys.exit("usage: python bench/axis_fit.py LABEL=RUN/models/iterI ...")
    print(f"Command: `{' '.join(['python bench/axis_fit.py', *sys.argv[1:]])}`\n")
    print("| model | output | R² x | corr x | R² y | corr y | R² z | corr z |")
    print("|---|---|---|---|---|---|---|---|")
    for arg in sys.argv[1:]:
        label, path = arg.split("=", 1)
        print("\n".join(model_rows(label, Path(path))))


if __name__ == "__main__":
    main()
