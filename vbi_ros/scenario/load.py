"""Read and validate scenario YAML; turn pydantic's errors into one clear line.

Files are read and parsed within the limits of :mod:`vbi_ros.scenario.limits` (size, UTF-8,
nodes, nesting, duplicate keys: :mod:`vbi_ros.scenario.reader`); values quoted in messages
are cut to a short length (:func:`vbi_ros.errors.shown`).
"""

from __future__ import annotations

import difflib
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from vbi_ros.errors import ScenarioError, VbiError, shown
from vbi_ros.scenario.damage import DamageModel
from vbi_ros.scenario.fields import NUMBER_NOT_BOOL
from vbi_ros.scenario.model import TAGS, Scenario
from vbi_ros.scenario.profiles import ProfileModel
from vbi_ros.scenario.reader import bounded_yaml, read_text
from vbi_ros.scenario.vehicles import VehicleParameters

MESSAGE_CHARS = 300
"""The validator's own explanation is cut to this many characters."""


@dataclass(frozen=True)
class LoadedScenario:
    """A validated scenario with the text it came from and its folder (for relative paths)."""

    scenario: Scenario
    text: str
    base_dir: Path
    source: str


def _known_fields() -> set[str]:
    names: set[str] = set()
    seen: set[type[BaseModel]] = set()

    def walk(cls: type[BaseModel]) -> None:
        if cls in seen:
            return
        seen.add(cls)
        for name, info in cls.model_fields.items():
            names.add(name)
            for sub in _models_in(info.annotation):
                walk(sub)

    walk(Scenario)
    return names


def _models_in(annotation: Any) -> list[type[BaseModel]]:
    found: list[type[BaseModel]] = []
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    for arg in getattr(annotation, "__args__", ()) or ():
        found.extend(_models_in(arg))
    meta = getattr(annotation, "__metadata__", None)
    if meta is not None:
        found.extend(_models_in(getattr(annotation, "__origin__", None)))
    return found


def _path(loc: tuple[object, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int) and not isinstance(part, bool):
            out += f"[{part}]"
        elif isinstance(part, str) and (part in TAGS or part.startswith("function-")):
            continue
        else:
            text = part if isinstance(part, str) else shown(part, 40)
            out += ("." if out else "") + (text if len(text) <= 80 else text[:77] + "...")
    return out or "(scenario)"


def _union_tags(union: Any, discriminator: str) -> tuple[str, ...]:
    """The discriminator values of an ``Annotated[A | B | ..., Field(discriminator=...)]``, in
    declaration order."""
    tags: list[str] = []
    for cls in typing.get_args(typing.get_args(union)[0]):
        info = cls.model_fields[discriminator]
        tags.extend(str(t) for t in typing.get_args(info.annotation))
    return tuple(tags)


def _tags_of(where: str, discriminator: str) -> str:
    """The allowed values of a discriminated union (pydantic does not list them when the
    discriminator is missing): vehicle models, damage types or profile types."""
    if discriminator == "model":
        union: Any = VehicleParameters
    elif discriminator != "type":
        return ""
    elif where.startswith("bridge.damage") or where.startswith("damage"):
        union = DamageModel
    else:
        union = ProfileModel
    return ", ".join(repr(t) for t in _union_tags(union, discriminator))


def _first_error(exc: ValidationError) -> Any:
    """The error reported: a misspelt field's "unknown" before its "missing"."""
    errors = exc.errors()
    return next((e for e in errors if e["type"] == "extra_forbidden"), errors[0])


def validation_error(exc: ValidationError, source: str) -> ScenarioError:
    """:func:`format_validation_error` as a :class:`ScenarioError` that also carries the
    field's dotted path (``field``), the value given (``value``) and pydantic's account of
    what is allowed (``allowed``)."""
    error = ScenarioError(format_validation_error(exc, source))
    err = _first_error(exc)
    error.field = _path(tuple(err["loc"]))
    error.value = err.get("input")
    error.allowed = " ".join(str(err["msg"]).removeprefix("Value error, ").split())
    return error


def format_validation_error(exc: ValidationError, source: str) -> str:
    """One line for the first error: where, the value, and what is allowed.

    A misspelt field shows up both as unknown and as missing; the unknown one is reported
    because it explains the other.
    """
    err = _first_error(exc)
    where = _path(tuple(err["loc"]))
    kind = err["type"]
    value = err.get("input")
    if kind == "missing":
        return f"{source}: {where}: required field is missing"
    if kind == "invalid_key":
        parent = _path(tuple(err["loc"])[:-1])
        return (f"{source}: {parent}: the key {shown(value, 40)} is not a field name (keys are "
                "text)")
    if kind == NUMBER_NOT_BOOL:
        field = str(err.get("ctx", {}).get("field", ""))
        inner = where if where != "(scenario)" else ""
        return f"{source}: {inner + '.' if inner else ''}{field} = {_bool_value(value, field)}: {err['msg']}"
    if kind == "extra_forbidden":
        field = str(err["loc"][-1])
        close = (difflib.get_close_matches(field, sorted(_known_fields()), n=1)
                 if len(field) <= 60 else [])
        hint = f" (did you mean '{close[0]}'?)" if close else ""
        return f"{source}: {where}: unknown field{hint}"
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        ctx = err.get("ctx", {})
        tag = str(ctx.get("discriminator", "type")).strip("'")
        allowed = ctx.get("expected_tags") or _tags_of(where, tag)
        if kind == "union_tag_not_found":
            one_of = f" (one of {allowed})" if allowed else ""
            return f"{source}: {where}.{tag}: required field is missing{one_of}"
        got = value.get(tag) if isinstance(value, dict) and tag in value else ctx.get("tag", None)
        return f"{source}: {where}.{tag} = {shown(got)}: must be one of {allowed}"
    msg = " ".join(str(err["msg"]).removeprefix("Value error, ").split())
    if len(msg) > MESSAGE_CHARS:
        msg = msg[:MESSAGE_CHARS - 3] + "..."
    quoted = shown(value) if not isinstance(value, dict) else "{...}"
    return f"{source}: {where} = {quoted}: {msg}"


def _bool_value(data: object, field: str) -> str:
    """The YAML spelling of the boolean at ``field`` (``key`` or ``key[i][j]``) of ``data``."""
    key, _, rest = field.partition("[")
    value = data.get(key) if isinstance(data, dict) else None
    for part in rest.rstrip("]").split("][") if rest else []:
        value = value[int(part)] if isinstance(value, (list, tuple)) else None
    return "true" if value is True else "false" if value is False else shown(value)


def safe_yaml(text: str, source: str, error: type[VbiError] = ScenarioError) -> Any:
    """``yaml.safe_load`` within the input limits (:func:`vbi_ros.scenario.reader.bounded_yaml`:
    nodes, nesting, duplicate keys...), with a one-line ``error`` giving the line and column
    of a problem."""
    return bounded_yaml(text, source, error)


def parse_scenario(text: str, base_dir: Path, source: str = "scenario") -> LoadedScenario:
    """Validate scenario YAML ``text``; raise :class:`ScenarioError` with one line."""
    data = safe_yaml(text, source)
    if not isinstance(data, dict):
        raise ScenarioError(f"{source}: a scenario must be a YAML mapping with 'bridge', "
                            f"'vehicles' and 'solver' (got {type(data).__name__})")
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise validation_error(exc, source) from None
    return LoadedScenario(scenario, text, base_dir, source)


def load_scenario(path: str | Path) -> LoadedScenario:
    """Read and validate a scenario file."""
    p = Path(path)
    text = read_text(p, "scenario")
    return parse_scenario(text, p.resolve().parent, str(p))
