"""Configuration stage: TOML text -> validated, frozen :class:`Config`.

Every key, its type, its default and its check live in :data:`SCHEMA`; the conversion into the
frozen dataclasses is derived from it. What involves several keys or the target (the rules,
:mod:`amb_codegen.admit`, a dry run of the quantizer) is checked one floor up, by the
admission, before anything is designed. Errors are :class:`~amb_codegen.errors.ConfigError`
naming the file and the dotted key.
"""

from __future__ import annotations

import difflib
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from amb_codegen.config.schema import SCHEMA
from amb_codegen.config.schema_bending import BENDING
from amb_codegen.config.sections import DEFAULT_NAME, BendingMode, Config
from amb_codegen.config.text import default_text
from amb_codegen.errors import ConfigError


def load(path: str | Path | None) -> Config:
    """Read and validate a configuration file's keys; ``None`` means the embedded default.

    The checks across keys and against the target are :func:`amb_codegen.admit.load`'s.

    Raises
    ------
    ConfigError
        Unreadable file, TOML syntax error, unknown key, wrong type or value out of range.
    """
    if path is None:
        return parse(default_text(), DEFAULT_NAME)
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(name, "", f"cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(name, "", "not UTF-8 text") from None
    return parse(text, name)


def parse(text: str, name: str = DEFAULT_NAME) -> Config:
    """Validate TOML ``text`` (reported as file ``name``) and build the :class:`Config`."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(name, "", f"TOML syntax: {exc}") from None
    rest = {k: v for k, v in raw.items() if k != "bending"}
    modes = _bending(raw.get("bending", []), name)
    return _build(_validate(_flatten(rest, name), name), name, modes)


def _bending(raw: Any, name: str) -> tuple[BendingMode, ...]:
    """The ``[[bending]]`` entries, each validated against :data:`BENDING` (``bending[k]``,
    ``k`` from 1, names an entry in the messages)."""
    if not isinstance(raw, list) or not all(isinstance(e, dict) for e in raw):
        raise ConfigError(name, "bending", "expected an array of tables ([[bending]])")
    out = []
    for k, entry in enumerate(raw, start=1):
        where = f"bending[{k}]"
        for key in entry:
            if key not in BENDING:
                near = _near(key, list(BENDING))
                hint = f"; did you mean {where}.{near[0]}?" if near else ""
                raise ConfigError(name, f"{where}.{key}", f"unknown key{hint}")
        values = {}
        for key, spec in BENDING.items():
            if key not in entry:
                if spec.required:
                    raise ConfigError(name, f"{where}.{key}", "missing (required)")
                values[key] = spec.check.convert(spec.default)
                continue
            msg = spec.check(entry[key])
            if msg:
                raise ConfigError(name, f"{where}.{key}", msg)
            values[key] = spec.check.convert(entry[key])
        out.append(BendingMode(**values))
    return tuple(out)


def _near(word: str, options: list[str]) -> list[str]:
    """The option ``word`` most likely means: one equal but for case, else the closest."""
    same = [o for o in options if o.lower() == word.lower()]
    return same[:1] or difflib.get_close_matches(word, options, n=1)


def _flatten(raw: Mapping[str, Any], name: str) -> dict[str, dict[str, Any]]:
    """Map the nested TOML tables onto SCHEMA's dotted section names; reject unknown keys."""
    out: dict[str, dict[str, Any]] = {}

    def walk(table: Mapping[str, Any], prefix: str) -> None:
        for key, value in table.items():
            dotted = f"{prefix}.{key}" if prefix else key
            if dotted in SCHEMA:
                if not isinstance(value, dict):
                    raise ConfigError(name, dotted, "expected a table")
                for sub, subval in value.items():
                    if isinstance(subval, dict) and f"{dotted}.{sub}" in SCHEMA:
                        walk({sub: subval}, dotted)  # a section inside a section
                        continue
                    if sub not in SCHEMA[dotted].keys:
                        near = _near(sub, list(SCHEMA[dotted].keys))
                        hint = f"; did you mean {dotted}.{near[0]}?" if near else ""
                        raise ConfigError(name, f"{dotted}.{sub}", f"unknown key{hint}")
                    out.setdefault(dotted, {})[sub] = subval
            elif isinstance(value, dict) and any(s.startswith(dotted + ".") for s in SCHEMA):
                walk(value, dotted)
            elif isinstance(value, dict):
                near = _near(dotted, list(SCHEMA))
                hint = f"; did you mean [{near[0]}]?" if near else ""
                raise ConfigError(
                    name, dotted, f"unknown key: there is no section [{dotted}]{hint}"
                )
            else:
                raise ConfigError(name, dotted, "unknown key")

    walk(raw, "")
    return out


def _validate(flat: dict[str, dict[str, Any]], name: str) -> dict[str, dict[str, Any]]:
    """Every key's value (given or default), each checked and converted."""
    values: dict[str, dict[str, Any]] = {}
    for section, sec in SCHEMA.items():
        given = flat.get(section, {})
        values[section] = {}
        for key, spec in sec.keys.items():
            dotted = f"{section}.{key}"
            if key not in given:
                if spec.required:
                    raise ConfigError(name, dotted, "missing (required)")
                raw = spec.default
            else:
                raw = given[key]
                msg = spec.check(raw)
                if msg:
                    raise ConfigError(name, dotted, msg)
            values[section][key] = spec.check.convert(raw)
    return values


def _build(
    values: dict[str, dict[str, Any]], name: str, bending: tuple[BendingMode, ...] = ()
) -> Config:
    """The :class:`Config`: each section's dataclass, or its single value, in its field."""
    fields: dict[str, Any] = {}
    for section, sec in SCHEMA.items():
        if sec.cls is None:
            fields.update(zip(sec.fields, values[section].values(), strict=True))
        else:
            fields[sec.field] = sec.cls(**values[section])
    return Config(**fields, bending=bending, source=name)
