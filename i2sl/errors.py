"""User-facing error type shared by every layer.

Any mistake a user can make (a bad config value, a missing file, a stale dataset) is raised as
:class:`UserError`; the CLI turns it into one line on stderr and exit code 2. Anything else is an
internal bug and keeps its traceback (shown with ``--debug``).
"""

from __future__ import annotations


class UserError(Exception):
    """A problem with the user's input: one line, names the offending key, value or file."""


class ConfigError(UserError):
    """A configuration value is missing, of the wrong type or out of range."""


def check(ok: bool, key: str, value: object, requirement: str) -> None:
    """Raise :class:`ConfigError` naming ``key=value`` unless ``ok``.

    Args:
        ok: the condition that must hold.
        key: dotted config key, e.g. ``"sim.physics_hz"``.
        value: the offending value, shown verbatim.
        requirement: what the value must satisfy, e.g. ``"must be > 0"``.
    """
    if not ok:
        raise ConfigError(f"{key}={value!r}: {requirement}")
