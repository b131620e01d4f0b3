"""One dispatch for every expert: ``flocking.expert`` picks the model (``flocking=`` group).

``flocking.expert=custom`` calls the user's function named by ``flocking.target``
(``pkg.module:function``, the :data:`Expert` signature); :func:`check_custom_expert` tries it once
on a given state before anything flies, and every call's answer is checked for its type and shapes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from i2sl.errors import UserError
from i2sl.flocking.config import FlockingConfig
from i2sl.flocking.olfati_saber import olfati_saber_expert
from i2sl.flocking.relative import FlockingCommand, Surroundings, from_truth
from i2sl.flocking.reynolds import reynolds_expert
from i2sl.flocking.reynolds_safe import reynolds_safe_expert
from i2sl.flocking.vasarhelyi import vasarhelyi_expert
from i2sl.targets import load_target

Expert = Callable[[FlockingConfig, Surroundings], FlockingCommand]
EXPERT_MODELS: dict[str, Expert] = {
    "reynolds": reynolds_expert,
    "reynolds_safe": reynolds_safe_expert,
    "olfati_saber": olfati_saber_expert,
    "vasarhelyi": vasarhelyi_expert,
}
NEEDS_VELOCITY = frozenset({"olfati_saber", "vasarhelyi"})  # experts that read relative velocities
COMMAND_FIELDS = ("migration", "reynolds", "command", "reynolds_sum")  # FlockingCommand's (E, F, 3) arrays


def needs_velocity(expert: str) -> bool:
    """Whether ``flocking.expert`` reads relative velocities (a custom expert may: it gets them)."""
    return expert in NEEDS_VELOCITY or expert == "custom"


def custom_expert(cfg: FlockingConfig) -> Expert:
    """The user's expert function named by ``flocking.target`` (imported once per process by Python)."""
    fn = load_target("flocking.target", cfg.target)
    if isinstance(fn, type) or not callable(fn):
        raise UserError(f"flocking.target={cfg.target!r}: is not a function (FlockingConfig, Surroundings) -> "
                        "FlockingCommand")
    return fn  # type: ignore[return-value]


def _checked(cfg: FlockingConfig, out: object, s: Surroundings, *, finite: bool = False) -> FlockingCommand:
    """A custom expert's answer, refused unless a FlockingCommand of (E, F, 3) float arrays."""
    where = f"flocking.target={cfg.target!r}"
    if not isinstance(out, FlockingCommand):
        raise UserError(f"{where}: returned {type(out).__name__}, not a FlockingCommand")
    want = s.to_leader.shape  # (E, F, 3)
    for name in COMMAND_FIELDS:
        v = getattr(out, name)
        if not isinstance(v, np.ndarray) or v.shape != want or not np.issubdtype(v.dtype, np.floating):
            got = f"{v.dtype} {v.shape}" if isinstance(v, np.ndarray) else type(v).__name__
            raise UserError(f"{where}: FlockingCommand.{name} is {got}, expected a float array of shape {want}")
        if finite and not np.isfinite(v).all():
            raise UserError(f"{where}: FlockingCommand.{name} holds NaN or inf at the first call")
    return out


def expert_of_surroundings(cfg: FlockingConfig, s: Surroundings) -> FlockingCommand:
    """The configured expert on given surroundings (true, or estimated from readings)."""
    if cfg.expert == "custom":
        return _checked(cfg, custom_expert(cfg)(cfg, s), s)
    return EXPERT_MODELS[cfg.expert](cfg, s)


def check_custom_expert(cfg: FlockingConfig, pos: np.ndarray, vel: np.ndarray) -> None:
    """Call ``flocking.expert=custom``'s function once and refuse a bad answer (before anything flies).

    Args:
        cfg: the flocking config (``cfg.target`` names the function).
        pos: (E, N, 3) a state to ask about [m] (the builder passes the line spawn).
        vel: (E, N, 3) velocities [m/s].

    Raises:
        UserError: the target does not import, is not a function, fails, or answers anything but a
            FlockingCommand of finite (E, F, 3) float arrays.
    """
    fn = custom_expert(cfg)
    s = from_truth(cfg, pos, vel)
    try:
        out = fn(cfg, s)
    except UserError:
        raise
    except Exception as exc:  # noqa: BLE001 - the user's code failed: name it in one line
        raise UserError(f"flocking.target={cfg.target!r}: failed on its first call ({type(exc).__name__}: {exc})") from None
    _checked(cfg, out, s, finite=True)


def expert_command(cfg: FlockingConfig, pos: np.ndarray, vel: np.ndarray | None = None) -> FlockingCommand:
    """The configured expert pi* for all followers of all worlds from the true state.

    A pure function of its arguments: a caller that needs the same answer twice (the executed
    expert and the labeller) passes the returned command along.

    Args:
        cfg: the flocking config (``cfg.expert`` and its parameters).
        pos: (E, N, 3) true positions [m], agent 0 the leader.
        vel: (E, N, 3) true velocities [m/s]; required by the experts that read them (:func:`needs_velocity`).
    """
    if vel is None and needs_velocity(cfg.expert):
        raise ValueError(f"flocking.expert={cfg.expert!r} needs velocities")
    return expert_of_surroundings(cfg, from_truth(cfg, pos, vel))
