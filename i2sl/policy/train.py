"""Supervised training of F1 and F2 on windows of expert-labelled samples (paper §3.3, §4.4)."""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from i2sl.policy.adam import FusedAdam
from i2sl.policy.augment import flip_z, mirror_windows, z_mirror
from i2sl.policy.config import ModelConfig, TrainerConfig
from i2sl.policy.features import FeatureLayout, encode, received_mask
from i2sl.policy.models import I2SLNet
from i2sl.policy.windows import split_by_episode, window_index


@dataclass
class TrainingData:
    """Sample rows sorted by track (iteration, episode, agent) and step.

    Attributes:
        iteration, episode, agent, step: (R,) row keys.
        leader: (R, C) float32 readings of the leader (C = 4, or 12 with messages).
        neighbours: (R, K, C) float32 readings of the other followers (ascending id).
        label_migration, label_reynolds: (R, 3) float32 expert labels [m/s].
        label_reynolds_sum: (R, 3) float32, the sum part of ``label_reynolds`` (``model.pooling=split``
            only; None otherwise).
    """

    iteration: np.ndarray
    episode: np.ndarray
    agent: np.ndarray
    step: np.ndarray
    leader: np.ndarray
    neighbours: np.ndarray
    label_migration: np.ndarray
    label_reynolds: np.ndarray
    label_reynolds_sum: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.step)


@dataclass
class TrainResult:
    """A trained network and how training went."""

    net: I2SLNet
    epochs: list[dict] = field(default_factory=list)  # per epoch: train/val losses
    best_epoch: int = 0  # best epoch of F2 (the harder head)
    best_epoch_f1: int = 0
    val_loss: float = float("inf")  # best validation loss (F1 + F2 MSE) [(m/s)^2]
    val_mse_migration: float = float("inf")
    val_mse_reynolds: float = float("inf")
    val_nmse_reynolds: float = float("inf")  # validation MSE / variance of the F2 label
    train_rows: int = 0
    val_rows: int = 0


def fit_normalisation(net: I2SLNet, leader: torch.Tensor, neighbours: torch.Tensor) -> None:
    """Per-channel mean/std of the encoded training inputs: the radio channels over received readings
    only, the 8 message and own-state channels (``layout.messages``) over every reading.

    A lost reading's message reads 0 (i2sl.contracts.readings); over received readings alone a
    height of about 1 m with millimetres of spread would put a lost one some 300 standard
    deviations out, in every window that holds one lost step. Over every reading the lost value
    is part of the spread, as it is part of what the network sees.
    """
    fit_encoded_normalisation(net, encode(leader, net.layout),
                              encode(neighbours.reshape(-1, leader.shape[-1]), net.layout))


def fit_encoded_normalisation(net: I2SLNet, leader: torch.Tensor, neighbours: torch.Tensor) -> None:
    """:func:`fit_normalisation` of readings already encoded: leader (R, C), neighbours (R', C)."""
    enc = torch.cat([leader, neighbours])
    v = net.layout.valid_index
    got = enc[:, v] > 0.5
    sample = enc[got] if got.any() else enc
    mean, std = sample.mean(dim=0), sample.std(dim=0)
    if net.layout.messages:  # the state channels follow the valid flag
        mean[v + 1:], std[v + 1:] = enc[:, v + 1:].mean(dim=0), enc[:, v + 1:].std(dim=0)
    # a channel that never varied in training (e.g. elevation when every quad flew at 45 m) is
    # left unscaled: dividing by its ~0 spread would blow up the first different value in flight
    flat = ~(std > 1e-3)
    mean, std = torch.where(flat, 0.0, mean), torch.where(flat, 1.0, std)
    mean[v], std[v] = 0.0, 1.0  # the valid flag stays 0/1
    net.set_normalisation(mean, std)


def _clip(labels: np.ndarray, clip: float) -> np.ndarray:
    if clip <= 0:
        return labels
    n = np.linalg.norm(labels, axis=-1, keepdims=True)
    return labels * np.minimum(1.0, clip / np.maximum(n, 1e-12))


def follow_shortfall(mig: torch.Tensor, n_m: torch.Tensor | None, u_m: torch.Tensor | None, rows: torch.Tensor,
                     tc: TrainerConfig) -> torch.Tensor | float:
    """(B,) ``follow_weight`` relu(|y| - p . y/|y|)^2: F1's output ``mig`` (B, 3) falling short of its label
    along the label's direction (a shorter chase loses the leader; a longer one is bounded by vmax). 0 when off."""
    if tc.follow_weight <= 0 or n_m is None or u_m is None:
        return 0.0
    return tc.follow_weight * torch.relu(_take(n_m, rows) - (mig.float() * _take(u_m, rows)).sum(-1)) ** 2


def shortfall_direction(labels: torch.Tensor, axes: str) -> tuple[torch.Tensor, torch.Tensor]:
    """(R, 1) length and (R, 3) unit direction of the labels (R, 3) along which a shortfall is measured
    (``trainer.shortfall_axes``): the whole vector (``xyz``) or its horizontal part (``xy``: z is 0 in
    both, so the output's vertical part never counts against a horizontal shortfall). 0 where the label is."""
    y = labels if axes == "xyz" else torch.cat([labels[:, :2], torch.zeros_like(labels[:, 2:])], dim=-1)
    n = y.norm(dim=-1, keepdim=True)
    return n, y / n.clamp(min=1e-9)


def close_weights(label_reynolds: np.ndarray, weight: float, threshold_ms: float) -> torch.Tensor:
    """(R,) float32 loss weight per row: 1 + ``weight`` where the Reynolds label (R, 3) [m/s] is longer
    than ``threshold_ms`` (a neighbour close by: the separation term grows as 1/d), else 1."""
    close = np.linalg.norm(label_reynolds, axis=-1) > threshold_ms
    return torch.from_numpy((1.0 + weight * close).astype(np.float32))


def train_model(data: TrainingData, model_cfg: ModelConfig, trainer_cfg: TrainerConfig, layout: FeatureLayout,
                seed: int, init: I2SLNet | None = None,
                on_batch: Callable[[int, int, int], None] | None = None) -> TrainResult:
    """Train F1 and F2 with Adam, an 80/20 split by episode and early stopping on validation loss.

    Args:
        data: sorted sample rows.
        model_cfg: architecture.
        trainer_cfg: optimiser and schedule.
        layout: feature layout (history, encoding, swarm size).
        seed: seed of the split, initialisation, shuffling and dropout.
        init: start from this network (warm start from the previous iteration), normalisation kept.
        on_batch: progress callback (epoch, batch, batches per epoch).
    """
    rng = np.random.default_rng(seed)
    threads = torch.get_num_threads()
    with torch.random.fork_rng(devices=[]):  # no global RNG side effects outside this function
        torch.manual_seed(seed)
        if trainer_cfg.threads:
            torch.set_num_threads(trainer_cfg.threads)
        try:
            return _train(data, model_cfg, trainer_cfg, layout, rng, init, on_batch)
        finally:
            torch.set_num_threads(threads)


def gather_windows(e_all: torch.Tensor, widx: torch.Tensor,
                   rows: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """The windows of ``rows`` (B,): (w (B, H) their row indices, leader (B, H, C), neighbours (K, B, H, C)).

    ``e_all`` (R, 1 + K, C) holds each row's leader reading then its K neighbours' (``widx`` (R, H)).
    The same values as ``e_all[w, 0]`` and ``e_all[w, 1:]`` moved neighbours-first, gathered whole
    rows at a time by one ``index_select`` (advanced indexing copies element by element, and a gather
    per agent copies rows of C floats; one row of (1 + K) C floats per window step is a third of that
    time), then laid out contiguously for F1 and F2.
    """
    w = widx.index_select(0, rows)  # (B, H)
    b, h = w.shape
    g = e_all.index_select(0, w.reshape(-1)).view(b, h, e_all.shape[1], e_all.shape[2])  # (B, H, 1+K, C)
    return w, g[:, :, 0].contiguous(), g[:, :, 1:].permute(2, 0, 1, 3).contiguous()


def _take(t: torch.Tensor, rows: torch.Tensor) -> torch.Tensor:
    """``t[rows]`` (rows (B,) int64) by whole-row copies (``index_select``; advanced indexing copies element-wise)."""
    return t.index_select(0, rows)


def resolve_device(name: str) -> torch.device:
    """``trainer.device``: "auto" is a CUDA GPU where torch sees one, else the CPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        from i2sl.errors import UserError

        raise UserError("trainer.device='cuda': torch sees no CUDA device here (use trainer.device=auto)")
    return torch.device(name)


def lr_factor(step: int, total: int, warmup: int, schedule: str) -> float:
    """Learning-rate multiplier at optimiser step ``step`` of ``total``.

    ``constant`` is the paper's fixed rate; ``cosine`` warms up linearly over ``warmup`` steps and
    then follows half a cosine to 0 at ``total`` (Loshchilov & Hutter 2017, SGDR without restarts).
    """
    if schedule == "constant":
        return 1.0
    if step < warmup:
        return (step + 1) / warmup
    span = max(total - warmup, 1)
    return 0.5 * (1.0 + math.cos(math.pi * min(step - warmup, span) / span))


def _train(data, model_cfg, tc, layout, rng, init, on_batch) -> TrainResult:  # noqa: ANN001
    device = resolve_device(tc.device)
    widx = torch.from_numpy(window_index(data.iteration, data.episode, data.agent, data.step, layout.history))
    val = split_by_episode(data.iteration, data.episode, tc.val_fraction, rng)
    tr_rows = np.flatnonzero(~val)
    va_rows = np.flatnonzero(val)
    if tc.val_samples and len(va_rows) > tc.val_samples:  # a fixed subset, the same every epoch
        va_rows = np.sort(rng.choice(va_rows, tc.val_samples, replace=False))
    lead = torch.from_numpy(np.ascontiguousarray(data.leader, dtype=np.float32))
    nb = torch.from_numpy(np.ascontiguousarray(data.neighbours, dtype=np.float32))
    y_m = torch.from_numpy(data.label_migration.astype(np.float32)).to(device)
    y_r = torch.from_numpy(_clip(data.label_reynolds, tc.label_clip_ms).astype(np.float32)).to(device)
    row_w = close_weights(data.label_reynolds, tc.close_weight, tc.close_label_ms).to(device)  # (R,)
    n_m = u_m = None  # (R,) |migration label| and (R, 3) its direction (trainer.follow_weight, shortfall_axes)
    if tc.follow_weight > 0:
        n_m, u_m = shortfall_direction(y_m, tc.shortfall_axes)
        n_m = n_m[:, 0]
    split = model_cfg.pooling == "split"
    if split:  # F2's sum part and mean part, each against its own label
        if data.label_reynolds_sum is None:
            raise ValueError("model.pooling=split needs label_reynolds_sum")
        y_s = torch.from_numpy(_clip(data.label_reynolds_sum, tc.label_clip_ms).astype(np.float32)).to(device)
        y_a = torch.from_numpy(_clip(data.label_reynolds - data.label_reynolds_sum,
                                     tc.label_clip_ms).astype(np.float32)).to(device)
        n_s, u_s = shortfall_direction(y_s, tc.shortfall_axes)  # (R, 1) |sum label|, (R, 3) its direction
    net = copy.deepcopy(init) if init is not None else I2SLNet(model_cfg, layout)
    with torch.no_grad():  # encode every row once (statistics and inputs alike); batches only gather
        ok_nb = received_mask(nb)  # (R, K) received (encode's sanitising reads the same mask)
        got = ok_nb.T.contiguous().to(device)  # (K, R)
        enc_lead, enc_nb = encode(lead, layout), encode(nb, layout, received=ok_nb)  # (R, C), (R, K, C)
        del lead, nb, ok_nb
        if init is None:  # the statistics of the training rows
            fit_encoded_normalisation(net, enc_lead[tr_rows], enc_nb[tr_rows].reshape(-1, enc_nb.shape[-1]))
        # (R, 1 + K, C): a row's leader then its neighbours, so a batch's windows gather in one copy
        e_all = torch.cat([net.standardise(enc_lead, inplace=True)[:, None], net.standardise(enc_nb, inplace=True)],
                          dim=1).to(device)
    del enc_lead, enc_nb
    widx = widx.to(device)
    net.to(device)
    # fused: one kernel for all parameters (the per-tensor Adam dominated small-batch steps); torch.optim's
    # Adam(fused=True) without torch.optim, which imports torch._dynamo (1-2 s of every training process)
    opt = FusedAdam(net.parameters(), lr=tc.lr, betas=(tc.beta1, tc.beta2), eps=tc.eps)
    mirror = flips = None  # trainer.mirror_z: the mirror of the standardised inputs, and its own coins
    if tc.mirror_z:
        mirror = z_mirror(net.mean.cpu(), net.std.cpu(), layout.encoding, layout.messages)
        flips = torch.Generator().manual_seed(int(rng.integers(2**62)))
    result = TrainResult(net=net, train_rows=len(tr_rows), val_rows=len(va_rows))
    # F1 and F2 are separate networks (paper §3.4): each ends with the weights of its own best epoch;
    # training stops when neither has improved for `patience` epochs
    best = {"f1": (float("inf"), copy.deepcopy(net.f1.state_dict()), 0),
            "f2": (float("inf"), copy.deepcopy(net.f2.state_dict()), 0)}
    stale = {"f1": 0, "f2": 0}
    var_r = float(y_r[va_rows].var(dim=0).sum()) if len(va_rows) else 1.0
    tr_t = torch.from_numpy(tr_rows)
    bs = tc.batch_size
    per_epoch = min(len(tr_t), tc.max_samples) if tc.max_samples else len(tr_t)
    batches = (per_epoch + bs - 1) // bs
    max_epochs = tc.epochs(warm=init is not None)  # a warm start needs fewer (docs/learning.md: the validation curves)
    total = batches * max_epochs
    autocast = torch.autocast(device.type, dtype=torch.bfloat16, enabled=tc.precision == "bf16")
    step = 0
    for epoch in range(max_epochs):
        net.train()
        order = tr_t[torch.randperm(len(tr_t))][:per_epoch].to(device)
        for b in range(batches):
            opt.lr = tc.lr * lr_factor(step, total, tc.warmup_steps, tc.schedule)
            rows = order[b * bs:(b + 1) * bs]
            w, lead_w, nb_w = gather_windows(e_all, widx, rows)  # (B, H), (B, H, C), (K, B, H, C)
            flip = None
            if mirror is not None:  # the loss is the same with both z flipped: flip the outputs, not the labels
                flip = (torch.rand(len(rows), generator=flips) < 0.5).to(device)
                lead_w, nb_w = mirror_windows(lead_w, flip, mirror), mirror_windows(nb_w, flip, mirror)
            if split:
                with autocast:
                    mig, part_a, part_s = net.split_heads_kmajor(lead_w, nb_w, net.window_received(got, w, rows))
                if flip is not None:
                    mig, part_a, part_s = (flip_z(t, flip) for t in (mig, part_a, part_s))
                err_m = ((mig.float() - _take(y_m, rows)) ** 2).sum(-1) + follow_shortfall(mig, n_m, u_m, rows, tc)  # (B,)
                err_r = (((part_a.float() - _take(y_a, rows)) ** 2).sum(-1)
                         + ((part_s.float() - _take(y_s, rows)) ** 2).sum(-1))
                if tc.repel_weight > 0:  # a repulsion weaker than the label's costs more than a stronger one
                    short = torch.relu(_take(n_s, rows)[:, 0] - (part_s.float() * _take(u_s, rows)).sum(-1))  # (B,)
                    err_r = err_r + tc.repel_weight * short**2
                rw = _take(row_w, rows)
                wb = rw / rw.sum()  # uniform 1/B unless trainer.close_weight
                loss = (err_m * wb).sum() + (err_r * wb).sum()
            else:
                with autocast:
                    mig, rey = net.heads_kmajor(lead_w, nb_w, net.window_received(got, w, rows))
                if flip is not None:
                    mig, rey = flip_z(mig, flip), flip_z(rey, flip)
                if tc.close_weight > 0:  # weighted mean over the batch (close encounters count more)
                    rw = _take(row_w, rows)
                    wb = rw / rw.sum()
                    loss = ((((mig.float() - _take(y_m, rows)) ** 2).sum(-1) * wb).sum()
                            + (((rey.float() - _take(y_r, rows)) ** 2).sum(-1) * wb).sum())
                else:
                    loss = (torch.mean((mig.float() - _take(y_m, rows)) ** 2) * 3
                            + torch.mean((rey.float() - _take(y_r, rows)) ** 2) * 3)
                if tc.follow_weight > 0:
                    loss = loss + follow_shortfall(mig, n_m, u_m, rows, tc).mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
            step += 1
            if on_batch is not None and b % 256 == 0:
                on_batch(epoch, b, batches)
        mse_m, mse_r = evaluate_mse(net, e_all, got, widx, y_m, y_r, va_rows if len(va_rows) else tr_rows)
        result.epochs.append({"epoch": epoch + 1, "val_loss": mse_m + mse_r, "val_mse_migration": mse_m,
                              "val_mse_reynolds": mse_r})
        for head, mse, module in (("f1", mse_m, net.f1), ("f2", mse_r, net.f2)):
            if mse < best[head][0] - 1e-9:
                best[head] = (mse, copy.deepcopy(module.state_dict()), epoch + 1)
                stale[head] = 0
            else:
                stale[head] += 1
        if min(stale.values()) >= tc.patience:
            break
    net.f1.load_state_dict(best["f1"][1])
    net.f2.load_state_dict(best["f2"][1])
    net.eval()
    net.to("cpu")
    result.val_mse_migration, result.val_mse_reynolds = best["f1"][0], best["f2"][0]
    result.val_loss = result.val_mse_migration + result.val_mse_reynolds
    result.val_nmse_reynolds = result.val_mse_reynolds / max(var_r, 1e-12)
    result.best_epoch = best["f2"][2]
    result.best_epoch_f1 = best["f1"][2]
    return result


@torch.no_grad()
def evaluate_mse(net: I2SLNet, e_all: torch.Tensor, got: torch.Tensor, widx: torch.Tensor,
                 y_m: torch.Tensor, y_r: torch.Tensor, rows: np.ndarray, batch: int = 4096) -> tuple[float, float]:
    """Mean squared error per vector ((m/s)^2, summed over x, y, z) of F1 and F2 on ``rows`` (fp32).

    ``e_all`` (R, 1 + K, C) and ``got`` (K, R) as the training loop holds them. ``batch`` windows at a
    time: at 4,096 a batch's activations stay in the cache (16,384 took half as long again).
    """
    net.eval()
    sm = sr = 0.0
    for b in range(0, len(rows), batch):
        r = torch.from_numpy(rows[b:b + batch]).to(e_all.device)
        w, lead_w, nb_w = gather_windows(e_all, widx, r)
        mig, rey = net.heads_kmajor(lead_w, nb_w, net.window_received(got, w, r))
        sm += float(((mig - _take(y_m, r)) ** 2).sum())
        sr += float(((rey - _take(y_r, r)) ** 2).sum())
    n = max(len(rows), 1)
    return sm / n, sr / n
