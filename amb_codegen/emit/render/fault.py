"""The context of ``amb_fault.h`` and ``amb_fault.c``: the bearings the detector (and the
recovery of ``amb_controller.c``) unrolls, each with its bit, coils and residual flag."""

from __future__ import annotations

from typing import Any

from amb_codegen import interface


def bearings() -> list[dict[str, Any]]:
    """Every bearing of the interface, in order."""
    return [
        {"name": b.name, "coils": list(b.coils), "bit": b.bit, "flag": "RESIDUAL_" + b.name}
        for b in interface.BEARINGS
    ]
