"""Typed, validated hyperparameters, and their text form for ``--set key=value``.

Each agent's config is a frozen dataclass whose fields carry a ``check`` in their metadata:
a predicate and the allowed range in words, so that a bad value fails at construction with a
message that names it, e.g. ``batch_size must be an integer >= 1, got 0``.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

C = TypeVar("C")


def field(default: Any, check: Callable[[Any], bool], allowed: str, doc: str = "") -> Any:
    """A dataclass field with a validity check and a description of the allowed values."""
    return dataclasses.field(
        default=default, metadata={"check": check, "allowed": allowed, "doc": doc}
    )


def positive(x: Any) -> bool:
    return _is_number(x) and x > 0


def non_negative(x: Any) -> bool:
    return _is_number(x) and x >= 0


def positive_int(x: Any) -> bool:
    return isinstance(x, int) and not isinstance(x, bool) and x >= 1


def fraction(x: Any) -> bool:
    return _is_number(x) and 0 < x <= 1


def layer_sizes(x: Any) -> bool:
    return isinstance(x, tuple) and len(x) >= 1 and all(positive_int(w) for w in x)


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def validate(config: Any) -> None:
    """Raises a ValueError naming the first field whose value is not allowed."""
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        check = f.metadata.get("check")
        if check is not None and not check(value):
            raise ValueError(f"{f.name} must be {f.metadata['allowed']}, got {value!r}")


def describe(cls: type) -> list[tuple[str, Any, str, str]]:
    """(name, default, allowed, doc) for every field of a config class."""
    return [
        (f.name, f.default, f.metadata.get("allowed", ""), f.metadata.get("doc", ""))
        for f in dataclasses.fields(cls)
    ]


def make_config(cls: type[C], values: Mapping[str, Any]) -> C:
    """``cls(**values)`` with a clear error for an unknown key."""
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - names)
    if unknown:
        raise ValueError(
            f"{cls.__name__} has no setting {unknown[0]!r}; settings: {', '.join(sorted(names))}"
        )
    return cls(**values)


def parse_settings(cls: type, pairs: list[str]) -> dict[str, Any]:
    """Parses ``key=value`` strings into typed values for the fields of ``cls``."""
    hints = typing.get_type_hints(cls)
    out: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        key = key.strip().replace("-", "_")
        if not sep:
            raise ValueError(f"--set expects key=value, got {pair!r}")
        if key not in hints:
            raise ValueError(
                f"{cls.__name__} has no setting {key!r}; settings: {', '.join(sorted(hints))}"
            )
        out[key] = _parse(hints[key], text.strip(), key)
    return out


def typed_settings(cls: type, values: Mapping[str, Any]) -> dict[str, Any]:
    """Settings given as values (``{"beta_h": 0, "hidden": [64, 64]}``) in the types the
    fields of ``cls`` declare (``0.0``, ``(64, 64)``), exactly as given: no text form in
    between, so no digits are lost. Text values are read as `parse_settings` reads them."""
    hints = typing.get_type_hints(cls)
    out: dict[str, Any] = {}
    for key, value in values.items():
        if key not in hints:
            raise ValueError(
                f"{cls.__name__} has no setting {key!r}; settings: {', '.join(sorted(hints))}"
            )
        out[key] = (
            _parse(hints[key], value.strip(), key)
            if isinstance(value, str)
            else _coerce(hints[key], value)
        )
    return out


def _coerce(hint: Any, value: Any) -> Any:
    """An int where the field is a float becomes the float, a list where it is a tuple the
    tuple; any other value stays as it is (the config's checks judge it)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        if value is None:
            return None
        hint = next(o for o in typing.get_args(hint) if o is not type(None))
    if typing.get_origin(hint) is tuple and isinstance(value, list | tuple):
        return tuple(value)
    if hint is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def _parse(hint: Any, text: str, key: str) -> Any:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [o for o in typing.get_args(hint) if o is not type(None)]
        if len(options) < len(typing.get_args(hint)) and text.lower() in ("none", "null", ""):
            return None
        for option in options[:-1]:  # e.g. ``float | str``: a number if it reads as one
            try:
                return _parse(option, text, key)
            except ValueError:
                pass
        hint = options[-1]
        origin = typing.get_origin(hint)
    try:
        if origin is tuple:
            item = typing.get_args(hint)[0]
            return tuple(item(t) for t in text.replace("x", ",").split(",") if t)
        if hint is bool:
            if text.lower() not in ("true", "false", "1", "0", "yes", "no"):
                raise ValueError(text)
            return text.lower() in ("true", "1", "yes")
        if hint is int:
            return int(text)
        if hint is float:
            return float(text)
        return hint(text)
    except ValueError:
        raise ValueError(f"setting {key}: cannot read {text!r} as {hint}") from None
