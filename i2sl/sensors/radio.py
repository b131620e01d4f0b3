"""The one signature every radio family keeps (``sensor.family``; the registry is :mod:`i2sl.sensors.radios`).

A radio is a :class:`Radio`: its readings of one stateful step (:meth:`Radio.readings`) and the
few places where families differ, each with the Wi-Fi default. The memoryless profiles of the
paper never reach a radio (:func:`i2sl.sensors.wireless.sense`); a radio decides whether a config
needs its stateful step (:meth:`Radio.stateful`).

Adding a radio: one module beside ``wifi.py`` with a subclass and its readings function, one
line in :data:`i2sl.sensors.radios.RADIOS` (or :func:`i2sl.sensors.radios.register_radio` from
user code), and a profile YAML under ``conf/sensor/`` (``docs/code-layout.md``, "How to add").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from i2sl.sensors.channel import SensorState, shadowing_step
from i2sl.sensors.config import SensorConfig
from i2sl.sensors.wireless import RadioModel


@dataclass(frozen=True, slots=True)
class RadioStep:
    """What a stateful step hands a radio: the links of every follower to every agent.

    Attributes:
        pos: (E, N, 3) positions [m], agent 0 the leader.
        rel: [x, y, z], each (E, F, N): link vectors p_j - p_i, follower i to agent j [m].
        own: (E, F, N) bool, a follower's own entry (never received).
        received: (E, F, N) bool, a packet arrived this step (own entries False); None for a radio
            without packet clocks (:attr:`Radio.packets` False).
        shadow: (E, F, N) this step's per-link state in the shadowing slot (shadowing [dB], or
            what the radio keeps there: :meth:`Radio.shadow_sigma`).
        state: the whole sensor state (a radio's own fields, e.g. the CSI hardware).
    """

    pos: np.ndarray
    rel: list[np.ndarray]
    own: np.ndarray
    received: np.ndarray | None
    shadow: np.ndarray
    state: SensorState


class Radio:
    """A radio family. Subclasses override :meth:`readings` and where they differ from Wi-Fi."""

    packets: bool = True  # readings come from packets on per-link clocks (sensor.rate_hz, packet_loss)

    def readings(self, cfg: SensorConfig, radio: RadioModel, step: RadioStep, rng: np.random.Generator) -> np.ndarray:
        """(E, F, N, 4) float32 readings of this step (layout of :mod:`i2sl.contracts.readings`)."""
        raise NotImplementedError

    def stateful(self, cfg: SensorConfig) -> bool:
        """Whether readings depend on earlier steps (every family but the memoryless Wi-Fi profiles)."""
        return True

    def tdma(self, cfg: SensorConfig) -> bool:
        """Whether the links share one channel in turn (a round-robin schedule of packet clocks)."""
        return False

    def pair_rate_hz(self, cfg: SensorConfig, agents: int) -> float:
        """Packets per second of one link (:meth:`tdma`: of one pair among ``agents``)."""
        return cfg.rate_hz

    def check_swarm(self, cfg: SensorConfig, followers: int) -> None:
        """Refuse a swarm this radio cannot serve (the root schema calls it)."""

    def carries_messages(self, cfg: SensorConfig) -> bool:
        """Whether a link's exchange can carry a few bytes of the sender's state (``sensor.messages``).

        A received packet of a Wi-Fi beacon or a CSI frame is measured, not decoded into the
        swarm's messages here; only a two-way ranging exchange (UWB) carries them.
        """
        return False

    def noise_mean_db(self, cfg: SensorConfig, folded_mean_db: float) -> float:
        """The mean loss [dB] :func:`~i2sl.sensors.wireless.invert_range_m` adds back (default: the folded noise's)."""
        return folded_mean_db

    def shadow_sigma(self, cfg: SensorConfig) -> float:
        """Standard deviation of the shadowing slot at a flight's first step (correlated shadowing [dB])."""
        return cfg.noise_sigma_db if cfg.noise_model == "correlated" else 0.0

    def next_shadow(self, cfg: SensorConfig, shadow: np.ndarray, rel_prev: np.ndarray, rel: np.ndarray,
                    rng: np.random.Generator) -> np.ndarray:
        """(E, N, N) the shadowing slot after the links moved from ``rel_prev`` to ``rel`` (E, N, N, 3) [m]."""
        if cfg.noise_model == "correlated" and cfg.noise_sigma_db > 0:
            return shadowing_step(shadow, rel_prev, rel, cfg.noise_sigma_db, cfg.shadowing_decorr_m, rng)
        return shadow

    def init_extra(self, cfg: SensorConfig, worlds: int, followers: int, rng: np.random.Generator) -> dict:
        """The radio's own :class:`~i2sl.sensors.channel.SensorState` fields, drawn at a flight's first step."""
        return {}
