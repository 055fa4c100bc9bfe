"""Checks of the arguments of the Python API (`validate.api`, `designer.api`), run before any
work: each returns the value in its plain form or raises an InputError (or the subclass given
as `error`) whose message names the keyword and the value, for example
"mass_kg must be a finite number > 0, got '256'".

What counts: a number is a real int or float, numpy scalars included, never a boolean or a
string; an integer is an int or a numpy integer (not 2.0, not True); a matrix is nested lists
or an array of such numbers, finite, of the stated shape. The file readers of `suite.files`
check the fields of files the same way.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from suite.errors import InputError

Error = type[InputError]


def prefixed(name: str, check: Callable[[], Any]) -> Any:
    """`check()`; an InputError it raises is raised again, of the same class, with its
    message prefixed by `name` (the keyword whose value a lower layer refused)."""
    try:
        return check()
    except InputError as exc:
        raise type(exc)(f"{name}: {exc}") from None


def show(value: Any) -> str:
    """The value as a message shows it: its repr on one line, cut at 60 characters."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def is_number(value: Any) -> bool:
    """A real number that is not a boolean (numpy scalars included)."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _bound(positive: bool, nonnegative: bool) -> str:
    return " > 0" if positive else " >= 0" if nonnegative else ""


def number(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False,
           error: Error = InputError) -> float:
    """A finite real number (> 0 if `positive`, >= 0 if `nonnegative`) as a float."""
    x = math.nan
    if is_number(value):
        try:
            x = float(value)
        except (OverflowError, ValueError):
            x = math.nan
    if not (math.isfinite(x) and (not positive or x > 0) and (not nonnegative or x >= 0)):
        raise error(f"{name} must be a finite number{_bound(positive, nonnegative)}, "
                    f"got {show(value)}")
    return x


def optional_number(name: str, value: Any, **kwargs: Any) -> float | None:
    """None, or `number(name, value, **kwargs)`."""
    return None if value is None else number(name, value, **kwargs)


def integer(name: str, value: Any, *, minimum: int | None = None, maximum: int | None = None,
            error: Error = InputError) -> int:
    """An integer (int or numpy integer, not a boolean, not a float) in [minimum, maximum]."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, bool | np.bool_)
    if ok:
        n = int(value)
        ok = (minimum is None or n >= minimum) and (maximum is None or n <= maximum)
    if not ok:
        bound = (f" in [{minimum}, {maximum}]" if minimum is not None and maximum is not None
                 else f" >= {minimum}" if minimum is not None
                 else f" <= {maximum}" if maximum is not None else "")
        raise error(f"{name} must be an integer{bound}, got {show(value)}")
    return int(value)


def boolean(name: str, value: Any, *, error: Error = InputError) -> bool:
    """True or False (a numpy boolean included)."""
    if not isinstance(value, bool | np.bool_):
        raise error(f"{name} must be True or False, got {show(value)}")
    return bool(value)


def string(name: str, value: Any, *, choices: Sequence[str] | None = None,
           error: Error = InputError) -> str:
    """A non-empty string without NUL or other control characters, that UTF-8 can hold (no
    lone surrogate) (one of `choices` if given)."""
    if choices is not None:
        if not isinstance(value, str) or value not in choices:
            raise error(f"{name} must be one of {', '.join(map(repr, choices))}, got "
                        f"{show(value)}")
        return value
    if (not isinstance(value, str) or not value or any(ord(ch) < 32 for ch in value)
            or not value.isprintable() and not _utf8(value)):
        raise error(f"{name} must be a non-empty UTF-8 string without control characters, got "
                    f"{show(value)}")
    return value


def _utf8(text: str) -> bool:
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def is_path(value: Any) -> bool:
    """A str or os.PathLike (what may name a file)."""
    return isinstance(value, str | os.PathLike)


def path(name: str, value: Any, *, error: Error = InputError) -> str | os.PathLike:
    """A file path: a non-empty str or os.PathLike, without NUL."""
    text = os.fspath(value) if is_path(value) else None
    if not isinstance(text, str) or not text or "\0" in text:
        raise error(f"{name} must be a file path (a non-empty str or os.PathLike without NUL), "
                    f"got {show(value)}")
    return value


def function(name: str, value: Any, *, error: Error = InputError) -> Callable | None:
    """None or something callable."""
    if value is not None and not callable(value):
        raise error(f"{name} must be None or a function, got {show(value)}")
    return value


def instance(name: str, value: Any, types: type | tuple[type, ...], what: str, *,
             optional: bool = True, error: Error = InputError) -> Any:
    """An instance of `types` (described as `what`), or None when `optional`."""
    if (value is None and optional) or isinstance(value, types):
        return value
    raise error(f"{name} must be {what}{' or None' if optional else ''}, got {show(value)}")


def sequence(name: str, value: Any, *, nonempty: bool = True, error: Error = InputError
             ) -> tuple[Any, ...]:
    """A list or tuple (any Sequence but a string, or a 1-D numpy array), non-empty if
    `nonempty`, as a tuple."""
    if isinstance(value, np.ndarray) and value.ndim == 1:
        value = tuple(value)
    if isinstance(value, str | bytes) or not isinstance(value, Sequence):
        raise error(f"{name} must be a list or tuple, got {show(value)}")
    if nonempty and not value:
        raise error(f"{name} must not be empty, got {show(value)}")
    return tuple(value)


def numbers_of(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False,
               error: Error = InputError) -> tuple[float, ...]:
    """A non-empty list or tuple of finite numbers, each checked as `name[i]`."""
    return tuple(number(f"{name}[{i}]", x, positive=positive, nonnegative=nonnegative,
                        error=error)
                 for i, x in enumerate(sequence(name, value, error=error)))


def matrix(name: str, value: Any, *, rows: int | None = None, cols: int | None = None,
           nonzero: bool = False, error: Error = InputError) -> np.ndarray:
    """A non-empty matrix of finite numbers (nested lists or an array; a flat list is one
    row) of rows x cols when given, not all zeros if `nonzero`, as a float array."""
    try:
        if isinstance(value, np.ndarray):
            ok = value.dtype.kind in "iuf"
            array = value
        else:
            cells = np.asarray(value, dtype=object)
            ok = cells.size > 0 and all(is_number(x) for x in cells.flat)
            array = cells
    except ValueError:  # ragged
        ok = False
    if not ok or not 1 <= np.ndim(array) <= 2 or np.size(array) == 0:
        raise error(f"{name} must be a non-empty matrix of numbers (nested lists or an array), "
                    f"got {show(value)}")
    try:
        out = np.atleast_2d(np.asarray(array, dtype=float))
    except OverflowError:
        out = np.full(np.shape(np.atleast_2d(array)), math.inf)
    if (rows is not None and out.shape[0] != rows) or (cols is not None and out.shape[1] != cols):
        want = f"{rows if rows is not None else 'n'} x {cols if cols is not None else 'm'}"
        raise error(f"{name} must be {want}, got {out.shape[0]} x {out.shape[1]}")
    if not np.all(np.isfinite(out)):
        raise error(f"{name} must be finite, got {show(value)}")
    if nonzero and not np.any(out):
        raise error(f"{name} must not be all zeros")
    return out
