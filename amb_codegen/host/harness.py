"""ctypes harness of the generated controller library (the C API of the README).

:meth:`CController.load` builds the ``amb_input_t`` / ``amb_output_t`` structures from
``manifest.json`` (field order, C type, count), declares ``amb_init`` / ``amb_step`` with explicit
``argtypes`` and ``restype``, and converts between physical values and raw integers with each
field's ``scale`` and ``offset`` (physical = (raw - offset) * scale).
"""

from __future__ import annotations

import ctypes
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from amb_codegen import interface
from amb_codegen.fixed import round_half_up

#: Mode codes of the C (:data:`amb_codegen.interface.MODE_CODES`, also in ``manifest.json``).
MODE_CODES: dict[str, int] = dict(interface.MODE_CODES)
#: Marks a period in which a harness switched the controller off (it was not stepped).
NOT_RUNNING = -1

_CTYPES: dict[str, Any] = {
    "int16_t": ctypes.c_int16,
    "uint16_t": ctypes.c_uint16,
    "int32_t": ctypes.c_int32,
    "uint32_t": ctypes.c_uint32,
}
_RANGES: dict[str, tuple[int, int]] = {
    "int16_t": (-(2**15), 2**15 - 1),
    "uint16_t": (0, 2**16 - 1),
    "int32_t": (-(2**31), 2**31 - 1),
    "uint32_t": (0, 2**32 - 1),
}


@dataclass(frozen=True)
class StepOutput:
    """One period's controller output in physical units: references [A], mode and flags."""

    i_ref: tuple[float, float, float, float]
    mode: int
    flags: int


class Controller(Protocol):
    """What :func:`amb_codegen.host.simulate.run` closes the loop with (C library or model)."""

    def init(self) -> None:
        """Reset every state."""

    def step(
        self,
        pos: Sequence[float],
        cur: Sequence[float],
        omega: float,
        amp_fault: int,
        speed_ok: int = 1,
        command: int = 0,
    ) -> StepOutput:
        """One period: positions [m], measured currents [A], speed [rad/s], fault bits, speed
        validity and command bits."""
        ...


@dataclass(frozen=True)
class FieldSpec:
    """One structure field as ``manifest.json`` describes it."""

    name: str
    ctype: str
    count: int
    scale: float | None
    offset: float

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> FieldSpec:
        """Parse one field entry; ``scale`` absent means a raw integer field."""
        if d["ctype"] not in _CTYPES:
            raise ValueError(f"field {d['name']}: unsupported ctype {d['ctype']!r}")
        scale = d.get("scale")
        return cls(
            name=str(d["name"]),
            ctype=str(d["ctype"]),
            count=int(d.get("count", 1)),
            scale=None if scale is None else float(scale),
            offset=float(d.get("offset", 0)),
        )

    @property
    def range(self) -> tuple[int, int]:
        """Smallest and largest raw value of the C type."""
        return _RANGES[self.ctype]

    def to_raw(self, value: float) -> int:
        """Physical value -> raw integer, rounded to nearest and saturated to the C type."""
        lo, hi = self.range
        raw = value if self.scale is None else value / self.scale + self.offset
        return min(max(round_half_up(raw), lo), hi)

    def to_raw_float(self, value: float) -> int:
        """:meth:`to_raw` of a float (the closed loop's inner loop: the same rounding,
        :func:`amb_codegen.fixed.round_half_up`'s float path, without its type dispatch)."""
        raw = value if self.scale is None else value / self.scale + self.offset
        r = math.floor(raw)
        if raw - r >= 0.5:
            r += 1
        lo, hi = _RANGES[self.ctype]
        return lo if r < lo else (hi if r > hi else r)

    def to_phys(self, raw: int) -> float:
        """Raw integer -> physical value ``(raw - offset) * scale`` (raw itself if unscaled)."""
        return float(raw) if self.scale is None else (raw - self.offset) * self.scale


def _structure(name: str, fields: Sequence[FieldSpec]) -> type[ctypes.Structure]:
    layout = [
        (f.name, _CTYPES[f.ctype] * f.count if f.count > 1 else _CTYPES[f.ctype]) for f in fields
    ]
    return type(name, (ctypes.Structure,), {"_fields_": layout})


@dataclass(frozen=True)
class CController:
    """The generated controller library, driven through ctypes.

    Build it with :meth:`load`. ``step_raw`` exchanges raw integers field by field; ``step``
    converts physical values with each field's scale and offset (inputs rounded and saturated
    to their C type, as an ADC would).
    """

    lib: ctypes.CDLL
    inputs: tuple[FieldSpec, ...]
    outputs: tuple[FieldSpec, ...]
    modes: dict[str, int]
    flags: dict[str, int]
    _in: Any = field(repr=False)
    _out: Any = field(repr=False)
    _fields: dict[str, FieldSpec] = field(repr=False)

    @classmethod
    def load(cls, lib_path: str | Path, manifest: Mapping[str, Any] | str | Path) -> CController:
        """Load ``lib_path`` and describe its structures with ``manifest`` (dict or file)."""
        doc: Mapping[str, Any] = (
            manifest
            if isinstance(manifest, Mapping)
            else json.loads(Path(manifest).read_text(encoding="utf-8"))
        )
        structs = doc["structs"]
        ins = tuple(FieldSpec.from_json(f) for f in structs["amb_input_t"])
        outs = tuple(FieldSpec.from_json(f) for f in structs["amb_output_t"])
        In, Out = _structure("amb_input_t", ins), _structure("amb_output_t", outs)
        lib = ctypes.CDLL(str(lib_path))
        lib.amb_init.argtypes = []
        lib.amb_init.restype = None
        lib.amb_step.argtypes = [ctypes.POINTER(In), ctypes.POINTER(Out)]
        lib.amb_step.restype = None
        return cls(
            lib=lib,
            inputs=ins,
            outputs=outs,
            modes={str(k): int(v) for k, v in doc["modes"].items()},
            flags={str(k): int(v) for k, v in doc["flags"].items()},
            _in=In(),
            _out=Out(),
            _fields={f.name: f for f in (*ins, *outs)},
        )

    def spec(self, name: str) -> FieldSpec:
        """The input or output field called ``name``."""
        for f in (*self.inputs, *self.outputs):
            if f.name == name:
                return f
        raise KeyError(name)

    def init(self) -> None:
        """``amb_init()``."""
        self.lib.amb_init()

    def step_raw(self, raw: Mapping[str, int | Sequence[int]]) -> dict[str, tuple[int, ...]]:
        """``amb_step`` with raw input integers (missing fields 0, except ``speed_ok``: 1, a
        valid speed); every output field, raw."""
        for f in self.inputs:
            v = raw.get(f.name, 1 if f.name == "speed_ok" else 0)
            if f.count == 1:
                setattr(self._in, f.name, int(v) if not isinstance(v, Sequence) else int(v[0]))
            else:
                arr = getattr(self._in, f.name)
                vals = v if isinstance(v, Sequence) else [v] * f.count
                for j in range(f.count):
                    arr[j] = int(vals[j])
        self.lib.amb_step(ctypes.byref(self._in), ctypes.byref(self._out))
        out: dict[str, tuple[int, ...]] = {}
        for f in self.outputs:
            v = getattr(self._out, f.name)
            out[f.name] = (int(v),) if f.count == 1 else tuple(int(x) for x in v)
        return out

    def step(
        self,
        pos: Sequence[float],
        cur: Sequence[float],
        omega: float,
        amp_fault: int,
        speed_ok: int = 1,
        command: int = 0,
    ) -> StepOutput:
        """One period with the C interface's fields in physical units (see :class:`Controller`).

        Inputs are converted with :meth:`FieldSpec.to_raw`, outputs with
        :meth:`FieldSpec.to_phys` (this is the closed-loop simulation's inner loop).
        """
        ins, outs = self._in, self._out
        p, c = self._pos.to_raw_float, self._cur.to_raw_float
        ins.pos = (p(float(pos[0])), p(float(pos[1])), p(float(pos[2])), p(float(pos[3])))
        ins.cur = (c(float(cur[0])), c(float(cur[1])), c(float(cur[2])), c(float(cur[3])))
        ins.omega = self._omega.to_raw_float(float(omega))
        ins.amp_fault = int(amp_fault) & 0xFFFF
        ins.speed_ok = int(speed_ok) & 0xFFFF
        ins.command = int(command) & 0xFFFF
        self.lib.amb_step(ctypes.byref(ins), ctypes.byref(outs))
        si = self._iref
        i = outs.i_ref
        return StepOutput(
            (si.to_phys(i[0]), si.to_phys(i[1]), si.to_phys(i[2]), si.to_phys(i[3])),
            int(outs.mode),
            int(outs.flags),
        )

    @property
    def _pos(self) -> FieldSpec:
        return self._fields["pos"]

    @property
    def _cur(self) -> FieldSpec:
        return self._fields["cur"]

    @property
    def _omega(self) -> FieldSpec:
        return self._fields["omega"]

    @property
    def _iref(self) -> FieldSpec:
        return self._fields["i_ref"]
