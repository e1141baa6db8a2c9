"""Model parameters written as text: on command lines (``--snn NAME=VALUE``) and in sweep grids.

One reader and one writer, so that what :func:`format_value` writes (the best sweep
point as a ``lava-proprio train`` command) :func:`parse_value` reads back as the same
value.
"""

from __future__ import annotations

import ast

__all__ = ["parse_value", "format_value", "split_values"]

_OPENING, _CLOSING = "([{", ")]}"


def _scalar(text: str):
    """A number (``1/3``: a fraction of two whole numbers, as a float), true/false, none
    (a parameter's "off") or, failing those, the word itself."""
    text = text.strip()
    numerator, slash, denominator = text.partition("/")
    if slash and numerator.strip().isdigit() and denominator.strip().isdigit() and int(denominator):
        return int(numerator) / int(denominator)
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    if text.lower() == "none":
        return None
    for number in (int, float):
        try:
            return number(text)
        except ValueError:
            pass
    return text


def parse_value(text: str):
    """A parameter value from text.

    A number (``1/3`` reads as the float it names), a comma list of numbers (a list),
    ``true``/``false``, ``none``, a word
    (``default``), or a Python literal in brackets or braces (``(250, 4000)``,
    ``{0: 3}``). Raises ValueError for brackets that do not hold a literal.
    """
    text = str(text).strip()
    if text[:1] in _OPENING:
        try:
            return ast.literal_eval(text)
        except (ValueError, SyntaxError):
            raise ValueError(f"{text!r} is not a Python literal") from None
    parts = [_scalar(v) for v in text.split(",")]
    return parts[0] if len(parts) == 1 else parts


def format_value(value) -> str:
    """The text :func:`parse_value` reads back as ``value`` (a tuple comes back as a tuple)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if value is None:
        return "none"
    if isinstance(value, list) and len(value) > 1 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return ",".join(repr(v) for v in value)
    if isinstance(value, (list, tuple, dict, float)):
        return repr(value)
    return str(value)


def split_values(text: str) -> list[str]:
    """``text`` split at the commas outside brackets: ``"0.01,(1,2),{0: 3}"`` -> three values.

    Raises ValueError for unbalanced brackets.
    """
    values, depth, start = [], 0, 0
    for i, c in enumerate(text):
        if c in _OPENING:
            depth += 1
        elif c in _CLOSING:
            depth -= 1
            if depth < 0:
                raise ValueError(f"unbalanced {c!r} in {text!r}")
        elif c == "," and depth == 0:
            values.append(text[start:i])
            start = i + 1
    if depth:
        raise ValueError(f"unclosed bracket in {text!r}")
    values.append(text[start:])
    return values
