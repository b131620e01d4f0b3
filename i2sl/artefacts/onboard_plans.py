"""Weight rearrangements and scratch buffers of the onboard runner (:mod:`i2sl.artefacts.onboard`).

Built once per loaded controller (plans) or per batch shape (scratch), so a decision allocates
almost nothing. Numpy only.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from i2sl.contracts.readings import AZ, EL, OWN, RSS, VALID


class OnboardNet(Protocol):
    """What a plan reads of a loaded controller (:class:`i2sl.artefacts.onboard.OnboardNet` has it).

    A protocol, so that this module needs nothing from the runner that uses it (no import cycle).
    """

    kind: str  # "set" or "paper"
    encoding: str  # "raw" or "sincos"
    history: int  # H
    channels: int  # encoded channels per reading
    link: int  # encoded link channels (4 raw, 5 sincos); the message and own-state ones follow
    raw_channels: int  # channels of a raw reading: 4, 12 with the messages, 15 with the relative filter
    floor_dbm: float  # RSS of a lost reading [dBm]
    mean: np.ndarray  # (C,) training mean per channel
    std: np.ndarray  # (C,) training std per channel
    f1: list[tuple[np.ndarray, np.ndarray]]  # (in, out) weights and (out,) biases per layer
    f2: list[tuple[np.ndarray, np.ndarray]]


def activation(name: str):  # noqa: ANN202 - in-place activation f(x, tmp) on float32 arrays
    def sigmoid(x: np.ndarray, tmp: np.ndarray) -> None:
        np.negative(x, out=x)
        with np.errstate(over="ignore"):  # exp overflows to inf for x < -88: 1 / inf = 0, as torch
            np.exp(x, out=x)
        x += 1.0
        np.reciprocal(x, out=x)

    def silu(x: np.ndarray, tmp: np.ndarray) -> None:  # x * sigmoid(x) = x / (1 + exp(-x))
        np.negative(x, out=tmp)
        with np.errstate(over="ignore"):
            np.exp(tmp, out=tmp)
        tmp += 1.0
        np.divide(x, tmp, out=x)

    def relu(x: np.ndarray, tmp: np.ndarray) -> None:
        np.maximum(x, 0.0, out=x)

    def tanh(x: np.ndarray, tmp: np.ndarray) -> None:
        np.tanh(x, out=x)

    return {"sigmoid": sigmoid, "silu": silu, "relu": relu, "tanh": tanh}[name]


def fold_first_layers(net: OnboardNet, state_major: bool) -> list[np.ndarray]:
    """F1's and F2's first layers with the standardisation and the bias folded in: (cols, n) float32 each.

    The input columns are the raw window as it comes (4 or 12 channels) with the cosine written
    over the azimuth, then the H sines, then a constant 1: ``state_major`` orders the raw part
    (h, channel) (one row per window), otherwise (channel, h) (the feature-major fast path).
    (x - mean) / std @ W + b = x @ (W / std) + (b - mean / std @ W) (computed in float64, rounded once).
    The 8 state channels of a model with the messages are not folded this way: the runner subtracts
    their mean (:func:`state_means`) before the matmul. A height of ~1 m with a spread of ~2 mm
    would otherwise cancel in float32 after a x500 scaling (an error of ~1e-5 m/s in the command).
    """
    h, c, raw = net.history, net.channels, net.raw_channels
    sincos = net.encoding == "sincos"
    raw_to_enc = [RSS, 1, 3, 4] if sincos else [RSS, AZ, EL, VALID]  # encoded channel of raw channel cc
    raw_to_enc += [net.link + i for i in range(raw - 4)]  # the message and own-state channels, as they are
    pairs = [(hh, cc) for hh in range(h) for cc in range(raw)] if state_major else \
        [(hh, cc) for cc in range(raw) for hh in range(h)]
    src = [hh * c + raw_to_enc[cc] for hh, cc in pairs]  # the training feature of each column
    if sincos:
        src += [hh * c + 2 for hh in range(h)]  # sin az of each state
    mean = np.tile(np.where(np.arange(c) < net.link, net.mean, 0.0), h)  # (H C,) the link channels' mean
    std = np.tile(net.std.astype(np.float64), h)
    out = []
    for w, b in (net.f1[0], net.f2[0]):
        w64 = w.astype(np.float64)  # (H C, n)
        bias = b.astype(np.float64) - (mean / std) @ w64  # (n,)
        out.append(np.vstack([w64[src] / std[src, None], bias[None]]).astype(np.float32))
    return out


def state_means(net: OnboardNet) -> np.ndarray | None:
    """(8,) float32 training means of the message and own-state channels, subtracted from the raw
    channels 4..11 before the first layer (:func:`fold_first_layers`); None without the messages."""
    return net.mean[net.link:].astype(np.float32).copy() if net.raw_channels > VALID + 1 else None


class Scratch:
    """Buffers of the generic path for one batch shape (B rows, K neighbours)."""

    def __init__(self, net: OnboardNet, b: int, k: int) -> None:
        h, c, f32 = net.history, net.channels, np.float32
        self.enc_lead = np.empty((b, h, c), f32)
        self.enc_nb = np.empty((b, k, h, c), f32)
        rows2 = b * k if net.kind == "set" else b
        self.h1 = [(np.empty((b, w.shape[1]), f32), np.empty((b, w.shape[1]), f32)) for w, _ in net.f1]
        self.h2 = [(np.empty((rows2, w.shape[1]), f32), np.empty((rows2, w.shape[1]), f32)) for w, _ in net.f2]
        self.out = np.empty((b, 3), f32)


class SetPlan:
    """The set model rearranged for speed (built once at load; equal up to float32 rounding).

    The fast path works feature-major ("transposed"): column j of its input matrix X (cols, rows)
    is one (slot, follower) window, row ``c H + h`` holds raw channel c (of 4 or 12) of state h, then come H
    rows of sin az and one row of ones. Every elementwise step then runs over long contiguous
    rows. The raw channels are copied as they come, the cosine overwrites the azimuth in place,
    and the standardisation (affine) and the bias are folded into the first layer (in float64,
    its columns permuted to this row order), so encoding is a copy, a sine and a cosine, and
    each layer one matmul ``W (n, in) @ X (in, rows)``.
    """

    def __init__(self, net: OnboardNet) -> None:
        self.sincos = net.encoding == "sincos"
        first = [np.ascontiguousarray(w.T) for w in fold_first_layers(net, state_major=False)]
        self.rows = first[0].shape[1]
        t = lambda layers: [(np.ascontiguousarray(w.T), b[:, None].copy()) for w, b in layers]  # noqa: E731
        self.f1 = [(first[0], None)] + t(net.f1[1:])  # (n, in) weights, (n, 1) biases
        self.f2 = [(first[1], None)] + t(net.f2[1:])
        self.raw_channels = net.raw_channels
        # what a lost raw reading holds in the channels it clears: the link (and message) ones
        self.lost = (float(net.floor_dbm),) + (0.0,) * (min(net.raw_channels, OWN.start) - 1)
        self.centre = state_means(net)  # subtracted from raw channels 4..11 (None: 4 channels)

    def state_channels(self, raw: np.ndarray, fin: np.ndarray) -> None:
        """With the messages, in place on the fast path's (C, H, S, B) raw channels (already sanitised
        in 0..7): a non-finite own-state value reads 0 (it survives a lost reading), and the 8 state
        channels lose their training mean (:func:`fold_first_layers`). ``fin`` (H, S, B) is scratch."""
        for c in range(len(self.lost), raw.shape[0]):
            np.isfinite(raw[c], out=fin)
            np.logical_not(fin, out=fin)
            np.copyto(raw[c], np.float32(0.0), where=fin)
        if self.centre is not None:
            for c, m in enumerate(self.centre, start=VALID + 1):
                raw[c] -= m


class SetScratch:
    """Buffers of the fast path for one (slots S, rows B) shape."""

    def __init__(self, plan: SetPlan, s: int, b: int, h: int) -> None:
        f32 = np.float32
        self.x = np.empty((plan.rows, s * b), f32)
        self.x[-1] = 1.0  # the bias row
        c = plan.raw_channels
        self.raw = self.x[:c * h].reshape(c, h, s, b)  # a view: raw channel c of state h of every column
        self.sin = self.x[c * h:(c + 1) * h].reshape(h, s, b) if plan.sincos else None
        self.ok = np.empty((h, s, b), bool)
        self.bad = np.empty((h, s, b), bool)
        self.fin = np.empty((h, s, b), bool)
        self.lead = self.x.reshape(plan.rows, s, b)[:, 0]  # (rows, B) strided view, BLAS-able
        self.nb = self.x.reshape(plan.rows, s, b)[:, 1:].reshape(plan.rows, (s - 1) * b)  # a view
        self.h1 = [(np.empty((w.shape[0], b), f32), np.empty((w.shape[0], b), f32)) for w, _ in plan.f1]
        self.h2 = [(np.empty((w.shape[0], (s - 1) * b), f32), np.empty((w.shape[0], (s - 1) * b), f32))
                   for w, _ in plan.f2]
        self.got = np.empty((s - 1, b), f32)
        self.a = np.empty((3, b), f32)
        self.tmp = np.empty((3, b), f32)
        self.norm = np.empty(b, f32)


class FollowerPlan:
    """One follower's decision in as few numpy calls as possible (the onboard, batch-of-one path).

    F1 and F2 run side by side as one network of twice the width: the first layer is
    ``[W1 | W2]`` (standardisation and bias folded in as in :class:`SetPlan`, rows in the
    row-major window order ``[H x (rss, cos az, el, valid[, the 8 state channels])] [H x sin az] [1]``), the deeper layers
    are block-diagonal. Row 0 (the leader) keeps the F1 half, rows 1..K (the neighbours) the F2 half.
    """

    def __init__(self, net: OnboardNet, slots: int) -> None:
        h, c, f32 = net.history, net.raw_channels, np.float32
        self.sincos = net.encoding == "sincos"
        first = fold_first_layers(net, state_major=True)
        self.layers = [(np.hstack(first), None)]
        for (w1, b1), (w2, b2) in zip(net.f1[1:], net.f2[1:], strict=True):
            blk = np.zeros((w1.shape[0] + w2.shape[0], w1.shape[1] + w2.shape[1]), f32)
            blk[:w1.shape[0], :w1.shape[1]], blk[w1.shape[0]:, w1.shape[1]:] = w1, w2
            self.layers.append((blk, np.concatenate([b1, b2])))
        self.x = np.empty((slots, first[0].shape[0]), f32)
        self.x[:, -1] = 1.0
        self.raw = self.x[:, :c * h].reshape(slots, h, c)
        self.az, self.sin = self.x[:, 1:c * h:c], self.x[:, c * h:(c + 1) * h]
        self.fin = np.empty((slots, h, c), bool)
        self.link = self.raw[..., :OWN.start]  # (S, H, 4 or 8) the channels a lost reading clears (a view)
        self.own = self.raw[..., OWN.start:] if c > OWN.start else None  # (S, H, 4 or 7) own state (and filter)
        self.bufs = [(np.empty((slots, w.shape[1]), f32), np.empty((slots, w.shape[1]), f32)) for w, _ in self.layers]
        self.lost = np.zeros(self.link.shape[-1], f32)  # a lost reading's link (and message) channels
        self.lost[RSS] = net.floor_dbm
        self.centre = state_means(net)  # subtracted from raw channels 4..11 (None: 4 channels)
        self.state = self.raw[..., VALID + 1:] if c > VALID + 1 else None  # (S, H, 8) a view

    def sanitise(self) -> np.ndarray:
        """(S, H) bool, the readings in :attr:`raw` that arrived valid and finite; in place, the others
        replaced by the lost value, and with the messages the own state kept (0 if not finite) and the
        8 state channels centred (i2sl.policy.features.sanitize)."""
        raw = self.raw
        if self.own is None:
            ok = np.isfinite(raw, out=self.fin).view(np.uint32)[..., 0] == 0x01010101  # all 4 channels finite
        else:  # the link and message channels decide
            fin = np.isfinite(raw, out=self.fin)
            ok = fin[..., :OWN.start].all(axis=-1)
            self.own[~fin[..., OWN.start:]] = 0.0
        ok &= raw[..., VALID] > 0.5
        self.link[~ok] = self.lost
        if self.centre is not None:
            self.state -= self.centre
        return ok
