"""The one warning for a training that the wall clock, not its budget of work, ended.

Every trainer here can be capped in seconds: a config's ``max_minutes`` or
``meta_seconds``, or the phase's time budget the harness hands over. Where
such a cap ends a training, what it learned depends on how fast this machine
ran and how loaded it was, so the same seed can give another policy, table
or score elsewhere. That is worth a warning, not a log line: the run's
results file still looks reproducible.
"""

from __future__ import annotations

import logging

__all__ = ["warn_wall_clock_stop"]


def warn_wall_clock_stop(
    logger: logging.Logger, what: str, seconds: float, done: str, cap: str
) -> None:
    """Warn that ``what`` stopped on its ``seconds`` cap after ``done``.

    Args:
        logger: The trainer module's logger (a warning, whatever its level).
        what: The training, e.g. ``"draco 7x7"`` or ``"MAML meta-training"``.
        seconds: The cap.
        done: How far it got, e.g. ``"12 of 350 iterations"``.
        cap: Where the cap came from, the knob to raise.
    """
    logger.warning(
        "%s stopped by its %.0f s wall-clock cap after %s: what it learned depends on "
        "this machine's speed and load, not on the seed alone; raise %s for a run "
        "that reproduces",
        what,
        seconds,
        done,
        cap,
    )
