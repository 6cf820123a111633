"""One base for every config that seqmotion saves as JSON: type checks, versions, added fields, save/load.

A config is a frozen dataclass that derives from :class:`VersionedConfig` and declares only

* its fields, each annotated ``bool``, ``int``, ``float``, ``str``, a ``Literal`` of strings, or
  one of these ``| None``;
* ``config_label``: how messages name it ("model config");
* ``config_version``: the version its files carry; a file of any other version is refused;
* ``added_field_defaults``: fields added after files of this version were written, each with the
  value that reproduces what those older files meant (so adding a field needs no version bump);
* ``load_error``: the error a bad file raises (building one in code always raises ``InputError``);
* :meth:`VersionedConfig.validate`: its range and cross-field checks.

Types are checked by field name because JSON written by hand, or by another tool, carries "1024"
or 1024.0 where an int belongs, and a message naming the field is the only useful one. Floats
given as ints are stored as floats (JSON does not tell 1 from 1.0); NaN and infinity are refused
in every float field, since no config means them.

The JSON record is the fields plus ``version`` (stored as a field where the config has one) and
whatever :meth:`VersionedConfig._record_tags` adds (the training configs' ``stage``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import types
import typing
from collections.abc import Mapping
from typing import Any, ClassVar, Literal, TypeVar, get_args, get_origin

from seqmotion.errors import CheckpointError, InputError, SeqmotionError
from seqmotion.fileio import atomic_write, read_text_file

C = TypeVar("C", bound="VersionedConfig")


class VersionedConfig:
    """Base of a frozen dataclass saved as versioned JSON (see the module docstring)."""

    config_label: ClassVar[str] = "config"
    config_version: ClassVar[int] = 1
    added_field_defaults: ClassVar[Mapping[str, Any]] = types.MappingProxyType({})
    load_error: ClassVar[type[SeqmotionError]] = CheckpointError

    def __post_init__(self) -> None:
        for name, spec in _field_specs(type(self)).items():
            object.__setattr__(self, name, spec.check(self.config_label, name, getattr(self, name)))
        version = getattr(self, "version", self.config_version)
        if version != self.config_version:
            raise InputError(f"{self.config_label} version {version} is not supported "
                             f"(expected {self.config_version})")
        self.validate()

    def validate(self) -> None:
        """Range and cross-field checks (raise ``InputError``); field types are checked already."""

    @classmethod
    def fields_of_type(cls, kind: type) -> tuple[str, ...]:
        """Names of the fields annotated ``kind`` (or ``kind | None``), in declaration order."""
        return tuple(name for name, spec in _field_specs(cls).items() if spec.kind is kind)

    # JSON ----------------------------------------------------------------------------------

    def _record_tags(self) -> dict[str, Any]:
        """Entries the JSON record carries besides the fields and ``version``."""
        return {}

    def to_dict(self) -> dict[str, Any]:
        """The JSON record: ``version``, the tags, every field, as plain JSON values."""
        return {"version": self.config_version, **self._record_tags(), **dataclasses.asdict(self)}

    def to_json(self) -> str:
        """The record as an indented JSON object with sorted keys."""
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"

    @classmethod
    def from_dict(cls: type[C], data: Any) -> C:
        """Rebuild a config from :meth:`to_dict`'s record; anything wrong raises ``load_error``."""
        return cls._from_fields(cls._checked_record(data))

    @classmethod
    def from_json(cls: type[C], text: str) -> C:
        """Parse :meth:`to_json`'s output."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise cls.load_error(f"{cls.config_label} is not valid JSON: {exc}") from exc
        return cls.from_dict(data)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write :meth:`to_json` atomically (a reader never sees half a file)."""
        with atomic_write(path) as handle:
            handle.write(self.to_json())

    @classmethod
    def load(cls: type[C], path: str | os.PathLike[str]) -> C:
        """Read a config written by :meth:`save`."""
        return cls.from_json(read_text_file(path, cls.load_error, cls.config_label))

    @classmethod
    def _checked_record(cls, data: Any) -> dict[str, Any]:
        """``data`` if it is a JSON object of this config's version."""
        if not isinstance(data, dict):
            raise cls.load_error(f"{cls.config_label} must be a JSON object, got {type(data).__name__}")
        version = data.get("version")
        if version != cls.config_version:
            raise cls.load_error(
                f"{cls.config_label} version {version!r} is not supported by this seqmotion (expected "
                f"{cls.config_version}); retrain or use the matching seqmotion release"
            )
        return data

    @classmethod
    def _from_fields(cls: type[C], record: Mapping[str, Any]) -> C:
        """Build the config from a checked record (tags removed); unknown or missing fields are refused."""
        names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
        fields = {k: v for k, v in record.items() if k != "version" or "version" in names}
        fields = {**cls.added_field_defaults, **fields}
        unknown = sorted(set(fields) - set(names))
        if unknown:
            raise cls.load_error(f"{cls.config_label} has unknown field(s): {', '.join(map(str, unknown))}")
        missing = sorted(set(names) - set(fields))
        if missing:
            raise cls.load_error(f"{cls.config_label} is missing field(s): {', '.join(missing)}")
        try:
            return cls(**fields)
        except InputError as exc:
            raise cls.load_error(f"invalid {cls.config_label}: {exc}") from exc


@dataclasses.dataclass(frozen=True)
class _FieldSpec:
    """What one field accepts: ``kind`` (bool, int, float, str or a Literal), maybe None too."""

    kind: Any
    optional: bool

    def describe(self) -> str:
        literal = get_origin(self.kind) is Literal
        text = "one of " + ", ".join(get_args(self.kind)) if literal else self.kind.__name__
        return f"{text} or None" if self.optional else text

    def check(self, label: str, name: str, value: Any) -> Any:
        """``value`` as stored (an int in a float field becomes a float); a wrong one raises InputError."""
        if value is None and self.optional:
            return value
        if get_origin(self.kind) is Literal:
            ok = isinstance(value, str) and value in get_args(self.kind)
        elif self.kind is bool:
            ok = isinstance(value, bool)
        elif self.kind is int:
            ok = isinstance(value, int) and not isinstance(value, bool)
        elif self.kind is float:
            ok = isinstance(value, int | float) and not isinstance(value, bool)
        else:
            ok = isinstance(value, str)
        if not ok:
            raise InputError(f"{label} field {name} must be {self.describe()}, got {value!r}")
        if self.kind is float:
            value = float(value)
            if not math.isfinite(value):
                raise InputError(f"{name} must be a finite number, got {value}")
        return value


_SPECS: dict[type, dict[str, _FieldSpec]] = {}
_KINDS = (bool, int, float, str)


def _field_specs(cls: type) -> dict[str, _FieldSpec]:
    """Every field's :class:`_FieldSpec`, read once per class from its annotations."""
    specs = _SPECS.get(cls)
    if specs is None:
        hints = typing.get_type_hints(cls)
        specs = {}
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            hint = hints[f.name]
            members = get_args(hint) if get_origin(hint) in (typing.Union, types.UnionType) else (hint,)
            kinds = [m for m in members if m is not type(None)]
            if len(kinds) != 1 or not (kinds[0] in _KINDS or get_origin(kinds[0]) is Literal):
                raise TypeError(f"{cls.__name__}.{f.name}: a config field must be bool, int, float, str or a "
                                f"Literal (optionally | None), not {hint!r}")
            specs[f.name] = _FieldSpec(kinds[0], len(kinds) < len(members))
        _SPECS[cls] = specs
    return specs


__all__ = ["VersionedConfig"]
