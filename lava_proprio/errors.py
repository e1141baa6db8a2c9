"""The one error type of bad input: it names the file and where in it the fault is.

Below every layer (imports nothing of the package), so that sensors, data, models,
training and deploy raise the same kind of error (and check counts the same way,
:func:`whole_number`) and the command line prints each
as one line (``lava-proprio CMD: error: FILE: field 'x', trial 3: what is wrong``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["InputError", "whole_number", "positive_number", "did_you_mean"]


class InputError(ValueError):
    """Bad input (a file, a field of it, a trial, a line of a stream), named in the message.

    A ValueError, so code that catches ValueError keeps working.

    Parameters
    ----------
    message : str
        What is wrong.
    path : str or Path, optional
        The file at fault.
    field : str, optional
        The field (dataset, attribute, layer, key) at fault.
    trial, channel, line : int, optional
        Where in the field.

    Examples
    --------
    >>> str(InputError("label 7 is outside the class list", path="d.h5", field="labels", trial=3))
    "d.h5: field 'labels', trial 3: label 7 is outside the class list"
    """

    def __init__(self, message: str, *, path=None, field: str | None = None, trial: int | None = None,
                 channel: int | None = None, line: int | None = None):
        self.path = None if path is None else str(path)
        self.field = field
        self.trial = trial
        self.channel = channel
        self.line = line
        self.reason = message
        where = [f"field '{field}'"] if field is not None else []
        where += [f"{k} {v}" for k, v in (("trial", trial), ("channel", channel), ("line", line)) if v is not None]
        text = ", ".join(where)
        text = f"{text}: {message}" if text else message
        super().__init__(f"{self.path}: {text}" if self.path is not None else text)


def whole_number(value, name: str, minimum: int = 1) -> int:
    """``value`` as an int if it is a whole number >= ``minimum``; a ValueError naming ``name`` otherwise.

    Refuses what ``int()`` would silently change: 2.5 (truncated), True (a
    flag, not a count) and text.
    """
    ok = not isinstance(value, (bool, np.bool_, str, bytes))
    try:
        ok = ok and int(value) == value
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    if int(value) < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {value!r}")
    return int(value)


def positive_number(value, name: str) -> float:
    """``value`` as a float if it is a finite number > 0; a ValueError naming ``name`` otherwise
    (text, a flag, NaN and infinity included: no rate, duration or gain of the package means
    anything at infinity, and it would fail later, far from the setting)."""
    ok = not isinstance(value, (bool, np.bool_, str, bytes))
    try:
        ok = ok and 0 < float(value) < float("inf")  # also rejects NaN
    except (TypeError, ValueError, OverflowError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def did_you_mean(name, choices) -> str:
    """``" (did you mean 'hybrid'?)"`` for the choice closest to a misspelt ``name``, or ``""``
    when none is close (difflib's ratio >= 0.6): the tail of an "unknown NAME" error."""
    import difflib

    close = difflib.get_close_matches(str(name), [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""
