"""Structured configs of the learned controller and its trainer. Stdlib only (no torch here)."""

from __future__ import annotations

from dataclasses import dataclass

from i2sl.errors import check

ARCHITECTURES = ("paper", "set")
POOLINGS = ("mean", "sum", "mean+sum", "split")  # model.pooling of the set architecture
ACTIVATIONS = ("sigmoid", "relu", "tanh", "silu")
ANGLE_ENCODINGS = ("raw", "sincos")
RECEIVED_RULES = ("newest", "window")
SCHEDULES = ("constant", "cosine")
PRECISIONS = ("fp32", "bf16")
SHORTFALL_AXES = ("xyz", "xy")
DEVICES = ("cpu", "auto", "cuda")


@dataclass(kw_only=True)
class ModelConfig:
    """F1 (leader readings -> migration) and F2 (other followers' readings -> Reynolds)."""

    name: str = "set"  # "paper" (one MLP over the concatenated input) or "set" (shared per-neighbour net, averaged)
    history: int = 5  # states per input window, s_{t-4..t} (paper eq. 10)
    hidden: int = 256  # hidden units per layer (paper: 256)
    layers: int = 2  # hidden layers (paper: 2)
    activation: str = "sigmoid"  # hidden activation (paper: sigmoid)
    dropout: float = 0.5  # dropout over the concatenated input (paper: 0.5)
    angle_encoding: str = "raw"  # "raw" angles (paper) or "sincos"
    received: str = "newest"  # set model: a neighbour joins F2's mean when its "newest" reading arrived, or any in its "window"
    pooling: str = "mean"  # set: pool the per-neighbour outputs by "mean", "sum", "mean+sum" (3 of each, added), or "split" (mean+sum, each part fitted to its own label)

    def __post_init__(self) -> None:
        check(self.name in ARCHITECTURES, "model.name", self.name, f"must be one of {ARCHITECTURES}")
        check(self.pooling in POOLINGS, "model.pooling", self.pooling, f"must be one of {POOLINGS}")
        check(self.name == "set" or self.pooling == "mean", "model.pooling", self.pooling,
              "applies to model=set only (model=paper concatenates its neighbours)")
        check(self.history >= 1, "model.history", self.history, "must be >= 1")
        check(self.hidden >= 1, "model.hidden", self.hidden, "must be >= 1")
        check(self.layers >= 1, "model.layers", self.layers, "must be >= 1")
        check(self.activation in ACTIVATIONS, "model.activation", self.activation, f"must be one of {ACTIVATIONS}")
        check(0 <= self.dropout < 1, "model.dropout", self.dropout, "must be in [0, 1)")
        check(self.angle_encoding in ANGLE_ENCODINGS, "model.angle_encoding", self.angle_encoding,
              f"must be one of {ANGLE_ENCODINGS}")
        check(self.received in RECEIVED_RULES, "model.received", self.received, f"must be one of {RECEIVED_RULES}")


@dataclass(kw_only=True)
class TrainerConfig:
    """Adam with the paper's settings, an 80/20 split by episode and early stopping."""

    lr: float = 1e-3  # Adam learning rate (paper: 1e-3)
    beta1: float = 0.9  # Adam beta1 (paper)
    beta2: float = 0.999  # Adam beta2 (paper)
    eps: float = 1e-8  # Adam epsilon (paper)
    batch_size: int = 32  # minibatch size (paper: 32)
    max_epochs: int = 30  # epoch cap
    patience: int = 4  # early stopping: epochs without validation improvement
    val_fraction: float = 0.2  # share of episodes held out for validation (paper: 20 %)
    max_samples: int = 0  # cap on training windows per epoch, drawn afresh each epoch (0 = all)
    label_clip_ms: float = 0.0  # clip the norm of the Reynolds label to this [m/s] (0 = off, the paper)
    threads: int = 0  # torch intra-op threads (0 = leave torch's default)
    schedule: str = "constant"  # learning rate over the run: "constant" (paper) or "cosine" (warm-up, then decay to 0)
    warmup_steps: int = 0  # linear warm-up of the cosine schedule [optimiser steps]
    precision: str = "fp32"  # matmul precision of the forward/backward pass: "fp32" or "bf16" (autocast; weights stay fp32)
    device: str = "cpu"  # "cpu", "cuda", or "auto" (a GPU where one exists, else the CPU)
    val_samples: int = 0  # cap on validation windows per epoch, a fixed random subset (0 = all)
    warm_max_epochs: int = 0  # epoch cap when warm-starting from the previous iteration's model (0: max_epochs)
    close_weight: float = 0.0  # extra loss weight of close encounters: a row whose Reynolds label exceeds close_label_ms weighs 1 + close_weight (0 = off)
    close_label_ms: float = 1.0  # Reynolds-label norm that marks a close encounter [m/s] (reynolds_safe: 3 m^2/s / d, i.e. d < 3 m for one neighbour)
    follow_weight: float = 0.0  # extra loss on F1 falling short of its label along the label's direction, w * relu(|y| - p . y/|y|)^2 (a follower that may not know where the leader is still chases it at full speed; 0 = off)
    # the axes on which follow_weight and repel_weight measure a shortfall: "xyz" (the label's 3-D direction)
    # or "xy" (its horizontal part only; the vertical is then fitted by the plain squared error). Under a
    # range-only radio "xyz" makes up a horizontal shortfall the net cannot avoid (no bearing) with a vertical
    # command larger than the label's (heights are in the messages), and that keeps the swarm apart; "xy"
    # collides far more (docs/platform.md, "The vertical the risk-averse loss bends")
    shortfall_axes: str = "xyz"
    mirror_z: bool = False  # train on each window or its vertical mirror, a coin per window and batch (i2sl.policy.augment): a vertical response odd in the heights
    repel_weight: float = 0.0  # extra loss on F2's sum part falling short of its label along the label's direction, w * relu(|y| - p . y/|y|)^2 (risk-averse repulsion; 0 = off); only model.pooling=split has a sum part, other poolings train as with 0

    def __post_init__(self) -> None:
        check(self.lr > 0, "trainer.lr", self.lr, "must be > 0")
        check(0 <= self.beta1 < 1, "trainer.beta1", self.beta1, "must be in [0, 1)")
        check(0 <= self.beta2 < 1, "trainer.beta2", self.beta2, "must be in [0, 1)")
        check(self.eps > 0, "trainer.eps", self.eps, "must be > 0")
        check(self.batch_size >= 1, "trainer.batch_size", self.batch_size, "must be >= 1")
        check(self.max_epochs >= 1, "trainer.max_epochs", self.max_epochs, "must be >= 1")
        check(self.patience >= 1, "trainer.patience", self.patience, "must be >= 1")
        check(0 < self.val_fraction < 1, "trainer.val_fraction", self.val_fraction, "must be in (0, 1)")
        check(self.max_samples >= 0, "trainer.max_samples", self.max_samples, "must be >= 0")
        check(self.label_clip_ms >= 0, "trainer.label_clip_ms", self.label_clip_ms, "must be >= 0")
        check(self.threads >= 0, "trainer.threads", self.threads, "must be >= 0")
        check(self.schedule in SCHEDULES, "trainer.schedule", self.schedule, f"must be one of {SCHEDULES}")
        check(self.warmup_steps >= 0, "trainer.warmup_steps", self.warmup_steps, "must be >= 0")
        check(self.precision in PRECISIONS, "trainer.precision", self.precision, f"must be one of {PRECISIONS}")
        check(self.device in DEVICES, "trainer.device", self.device, f"must be one of {DEVICES}")
        check(self.val_samples >= 0, "trainer.val_samples", self.val_samples, "must be >= 0 (0: all)")
        check(self.close_weight >= 0, "trainer.close_weight", self.close_weight, "must be >= 0 (0: off)")
        check(self.close_label_ms > 0, "trainer.close_label_ms", self.close_label_ms, "must be > 0")
        check(self.repel_weight >= 0, "trainer.repel_weight", self.repel_weight, "must be >= 0 (0: off)")
        check(self.follow_weight >= 0, "trainer.follow_weight", self.follow_weight, "must be >= 0 (0: off)")
        check(self.shortfall_axes in SHORTFALL_AXES, "trainer.shortfall_axes", self.shortfall_axes,
              f"must be one of {SHORTFALL_AXES}")
        check(self.warm_max_epochs >= 0, "trainer.warm_max_epochs", self.warm_max_epochs, "must be >= 0 (0: max_epochs)")

    def epochs(self, warm: bool) -> int:
        """Epoch cap of a run: ``warm_max_epochs`` when warm-starting (if set), else ``max_epochs``."""
        return self.warm_max_epochs if warm and self.warm_max_epochs else self.max_epochs


DISTILL_TEACHERS = ("model", "expert")


@dataclass(kw_only=True)
class DistillConfig:
    """A small controller trained by DAgger against the iteration's network (i2sl distill).

    The student's architecture is the ``model`` group (``i2sl distill`` selects ``model=tiny``);
    it is trained on the iteration's aggregate, then flies ``rounds`` rounds of collection
    episodes whose visited states the teacher labels, each round added to its training data.
    """

    teacher: str = "model"  # who labels: "model" (the iteration's network, F1 and F2 outputs) or "expert" (the oracle)
    rounds: int = 2  # DAgger rounds flown by the student after the first fit
    episodes: int = 32  # collection episodes per round
    worlds: int = 32  # episodes flown in parallel
    beta: float = 0.0  # share of follower-steps flown by the expert in the rounds (coin per follower per step)
    epochs: int = 12  # epoch cap of each fit (early stopping as trainer.patience)

    def __post_init__(self) -> None:
        check(self.teacher in DISTILL_TEACHERS, "distill.teacher", self.teacher, f"must be one of {DISTILL_TEACHERS}")
        check(self.rounds >= 0, "distill.rounds", self.rounds, "must be >= 0")
        check(self.episodes >= 1, "distill.episodes", self.episodes, "must be >= 1")
        check(self.worlds >= 1, "distill.worlds", self.worlds, "must be >= 1")
        check(0 <= self.beta <= 1, "distill.beta", self.beta, "must be in [0, 1]")
        check(self.epochs >= 1, "distill.epochs", self.epochs, "must be >= 1")
