"""Reusable validated field types for scenario models (SI units)."""

from __future__ import annotations

import functools
import math
import types
import typing
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, model_validator
from pydantic_core import PydanticCustomError

from vbi_ros.scenario.limits import MAX_NAME_CHARS

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegative = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Fraction = Annotated[float, Field(ge=0, lt=1, allow_inf_nan=False)]


def _stiffness(value: object) -> object:
    """Support stiffness: a number >= 0, ``inf``/``fixed`` (rigid) or ``free`` (0)."""
    if isinstance(value, str):
        word = value.strip().lower()
        if word in ("fixed", "inf", ".inf", "infinity", "rigid"):
            return math.inf
        if word == "free":
            return 0.0
    return value


SupportStiffness = Annotated[
    float,
    BeforeValidator(_stiffness),
    Field(ge=0, description="N/m or N·m/rad; 0/free, inf/fixed, or a spring"),
]


def _takes_number(annotation: Any) -> bool:
    """Whether ``annotation`` accepts a number (float or int) but not a bool."""
    if annotation is bool:
        return False
    if annotation in (float, int):
        return True
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _takes_number(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(annotation)
        return bool not in args and any(_takes_number(a) for a in args)
    return False


def _items(annotation: Any) -> tuple[Any, ...] | None:
    """The item annotations of a list or tuple annotation (None for anything else); a
    homogeneous ``list[X]`` or ``tuple[X, ...]`` gives ``(X,)``."""
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        return _items(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(annotation):
            found = _items(arg)
            if found is not None:
                return found
        return None
    if origin is list:
        return typing.get_args(annotation)[:1]
    if origin is tuple:
        args = typing.get_args(annotation)
        return args[:1] if len(args) == 2 and args[1] is Ellipsis else args
    return None


def _bool_at(value: object, annotation: Any, depth: int = 0) -> str | None:
    """Where ``value`` puts a bool that ``annotation`` wants to be a number: ``""`` for the
    value itself, ``"[i]"`` or ``"[i][j]"`` inside lists; None if nowhere."""
    if isinstance(value, bool):
        return "" if _takes_number(annotation) else None
    if isinstance(value, (list, tuple)) and depth < 3:
        items = _items(annotation)
        if not items:
            return None
        for i, v in enumerate(value):
            inner = _bool_at(v, items[min(i, len(items) - 1)], depth + 1)
            if inner is not None:
                return f"[{i}]{inner}"
    return None


@functools.cache
def _numeric_fields(cls: type[BaseModel]) -> dict[str, Any]:
    """Annotations of the fields of ``cls`` that take numbers or lists (cached per class)."""
    return {name: info.annotation for name, info in cls.model_fields.items()
            if _takes_number(info.annotation) or _items(info.annotation) is not None}


NUMBER_NOT_BOOL = "number_not_bool"
"""pydantic error type of a boolean given for a number; its ``ctx`` has ``field`` (relative to
the error's location, e.g. ``axle_mass[1]``) and ``value``."""


class Strict(BaseModel):
    """Base model: unknown fields are errors, models are immutable, and a boolean is never
    taken for a number (pydantic alone would read ``length: true``, or ``yes``, as 1.0)."""

    # defer_build: a model's validator is built at its first use, not when its class is made.
    # Importing the ~40 scenario models otherwise builds one validator each, most of them only
    # ever used inside Scenario's (~30 ms of a ~0.45 s `vbi-ros simulate`).
    model_config = ConfigDict(extra="forbid", frozen=True, defer_build=True)

    @model_validator(mode="before")
    @classmethod
    def _no_bool_for_number(cls, data: Any) -> Any:
        if isinstance(data, dict):
            numeric = _numeric_fields(cls)
            for key, value in data.items():
                if isinstance(value, (bool, list, tuple)) and key in numeric:
                    where = _bool_at(value, numeric[key])
                    if where is not None:
                        raise PydanticCustomError(
                            NUMBER_NOT_BOOL, "must be a number, not true/false (YAML reads yes, "
                            "no, on and off as booleans too)", {"field": f"{key}{where}"})
        return data


def _file_name(value: str) -> str:
    """A name that is also an output file name: no folders in it, not too long."""
    if not value.strip():
        raise ValueError("must not be empty (it names the output file)")
    if len(value) > MAX_NAME_CHARS:
        raise ValueError(f"at most {MAX_NAME_CHARS} characters (it names the output file), "
                         f"got {len(value)}")
    if "/" in value or "\\" in value or value in (".", ".."):
        raise ValueError("must be a plain file name: no '/' or '\\', not '.' or '..' (it names "
                         "the output file, which stays in the output folder)")
    if any(ord(c) < 32 or ord(c) == 127 for c in value):
        raise ValueError("must not contain control characters (it names the output file)")
    return value


FileName = Annotated[str, AfterValidator(_file_name)]
"""A scenario ``name``: at most MAX_NAME_CHARS characters, no path separators, not '.'/'..'."""


DirectionName = Literal["left_to_right", "right_to_left"]
