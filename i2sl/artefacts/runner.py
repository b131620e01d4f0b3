"""The one base of the exported runners (npz, ONNX Runtime, the host C build): load, refuse, command.

A runner opens its artefact (:meth:`ExportedRunner.open`: the format's own reader, which checks
what the format records: the npz file its sha256), says what the model was exported for
(``kind``, ``followers``, ``floor_dbm``, ``messages``, and ``baked_vmax_ms`` where the bound is
in its code), and answers a batch of windows (:meth:`ExportedRunner.decide_window`).
:meth:`ExportedRunner.load` refuses a missing artefact and one that does not fit this run
(:func:`i2sl.artefacts.fit.refuse_unfit`); :meth:`ExportedRunner.command` checks the window (its
length and its reading channels: 4, or 12 with ``sensor.messages``) and shapes the answer. Torch-free.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar, Self

import numpy as np

from i2sl.artefacts.fit import refuse_unfit
from i2sl.contracts.controllers import ReadingsController
from i2sl.contracts.readings import WIDTHS, ReadingWindow, channel_count, refuse_channels
from i2sl.errors import UserError


def check_channels(readings: np.ndarray, channels: int, source: str, messages: bool, ekf: bool = False) -> None:
    """Refuse raw readings (..., C) whose channel count C is not the model's ``channels`` (one line)."""
    if readings.shape[-1] != channels:
        raise UserError(refuse_channels(source, messages, ekf, readings.shape[-1]))


def recorded_channels(channels: int, source: object, recorded_filter: str | None) -> tuple[bool, str | None]:
    """(messages, relative filter or None) of an artefact that records ``channels`` per reading and,
    with 15, the filter behind channels 12..14 (``recorded_filter``; absent before it was recorded: ekf).

    Raises:
        UserError: a channel count no reading has.
    """
    if channels not in WIDTHS:
        raise UserError(f"{source}: records {channels} reading channels, not one of {WIDTHS} (export it again)")
    ekf = channels == channel_count(True, True)
    return channels > channel_count(False), (recorded_filter or "ekf") if ekf else None


class ExportedRunner(ReadingsController):
    """An exported model behind the readings interface. Subclasses set the attributes and two methods."""

    what: ClassVar[str] = "exported controller"  # named when the artefact is missing
    kind: str  # model.name it was trained with: "set" or "paper" (a fixed swarm size)
    history: int  # reading window length H
    followers: int  # the swarm size it was trained for
    floor_dbm: float  # the sensor sensitivity it was trained with [dBm]
    baked_vmax_ms: float | None = None  # the command bound built into its code (ONNX, C) [m/s], or None
    messages: bool = False  # it reads the 8 message and own-state channels (sensor.messages)
    relative_filter: str | None = None  # and the 3 channels of this relative filter (sensor.relative_ekf)
    raw_channels: int = channel_count(False)  # channels per reading it takes: 4, 12 with the messages, 15 with a filter
    source: str = ""  # its artefact (named when readings of another channel count are refused)

    @classmethod
    def open(cls, path: Path, *, vmax_ms: float, name: str) -> Self:
        """The runner of the artefact at ``path`` (the format's own checks)."""
        raise NotImplementedError

    @classmethod
    def needs(cls, path: Path) -> tuple[Path, Path]:
        """The file whose absence is reported (first) and the one a misfit is reported against."""
        return path, path

    def decide_window(self, window: ReadingWindow) -> np.ndarray:
        """(E * F, 3) or (E, F, 3) setpoints [m/s] of a window whose length is checked."""
        raise NotImplementedError

    def command(self, window: ReadingWindow) -> np.ndarray:
        """(E, F, 3) setpoints [m/s], finite and bounded by vmax whatever the readings hold."""
        e, f, h = window.readings.shape[:3]
        if h != self.history:
            raise ValueError(f"reading window has {h} states, the model needs {self.history}")
        check_channels(window.readings, self.raw_channels, self.source or f"the {self.what}", self.messages,
                       self.relative_filter is not None)
        return np.asarray(self.decide_window(window)).reshape(e, f, 3).astype(np.float64, copy=False)

    @classmethod
    def load(cls, path: str | Path, *, vmax_ms: float, followers: int, floor_dbm: float, hint: str,
             name: str | None = None, messages: bool | None = None, relative_filter: str | None = None) -> Self:
        """The runner of ``path``, refusing a missing artefact or one that cannot fly this swarm as configured.

        ``messages`` is ``sensor.messages`` of this run (None: not checked here; :meth:`command`
        still refuses readings of another channel count); ``relative_filter`` the filter behind its
        channels 12..14 (None: none), checked with it.

        Raises:
            UserError: a missing or damaged artefact (``hint`` says how to make it); a misfit
                (:func:`~i2sl.artefacts.fit.refuse_unfit`).
        """
        path = Path(path)
        missing, where = cls.needs(path)
        if not all(p.is_file() for p in {missing, where}):
            raise UserError(f"no {cls.what}: {missing} is missing (run `{hint}`)")
        ctrl = cls.open(path, vmax_ms=vmax_ms, name=name or cls.name)
        refuse_unfit(where, ctrl.kind, ctrl.followers, ctrl.floor_dbm, followers=followers, floor_dbm=floor_dbm,
                     baked_vmax_ms=ctrl.baked_vmax_ms, vmax_ms=vmax_ms, trained_messages=ctrl.messages,
                     messages=messages, trained_filter=ctrl.relative_filter, relative_filter=relative_filter)
        return ctrl
