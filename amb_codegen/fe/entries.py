"""Bending modes of a free-free FE rotor -> the configuration's ``[[bending]]`` entries.

The configuration measures the planes' axial positions from the rotor's COG; an FE model
measures its nodes from its own origin (ROSS: the shaft's left end). The COG is the FE rotor's
own, read from its mass matrix (:func:`amb_codegen.fe.freefree.rigid`), and a plane at
``position`` from the COG is at ``z = cog + position`` in the model (``z = cog - position``
with ``flip``: the model's axis points the other way). Each mode's shape is read at the four
planes by the element's cubic Hermite interpolation, its sign chosen so that the rotor's end
at the configuration's negative side moves positively. Modal mass: the rotor's mass unless
given (then the shape values are of order one: mean phi^2 = 1 on a uniform beam).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amb_codegen.config import BendingMode
from amb_codegen.errors import ConfigError
from amb_codegen.fe.freefree import FreeFree, Rigid, displacement, modes, nodes, plane, rigid

#: The ``[[bending]]`` entries' damping where the FE model has none (its default).
DEFAULT_DAMPING = 0.002
#: The configuration keys of the four planes: actuators A, B, sensors A, B.
PLANE_KEYS = ("bearing.A.position", "bearing.B.position", "sensor.A.position", "sensor.B.position")
#: Significant digits of the numbers written (the FE model's own accuracy is no better).
DIGITS = 6


@dataclass(frozen=True)
class Planes:
    """The AMB planes' axial positions from the COG [m], as the configuration ``source``
    gives them: actuators (A, B) and sensors (A, B)."""

    actuator: tuple[float, float]
    sensor: tuple[float, float]
    source: str


@dataclass(frozen=True)
class Conversion:
    """The entries and what they were derived with.

    ``rigid``: the FE rotor as a rigid body (model coordinates); ``sense``: +1 (or -1 with
    ``flip``) in z_model = rigid.cog + sense * position; ``ends``: the rotor's ends from its
    COG (configuration coordinates, lower first); ``nodes``: per entry, its shape's zero
    crossings from the COG; ``modelled_damping``: the damping came from the model's C.
    """

    rigid: Rigid
    sense: float
    ends: tuple[float, float]
    entries: tuple[BendingMode, ...]
    nodes: tuple[tuple[float, ...], ...]
    modelled_damping: bool


def convert(
    model: FreeFree,
    planes: Planes,
    count: int = 1,
    modal_mass: float | None = None,
    flip: bool = False,
) -> Conversion:
    """The ``count`` lowest bending modes of ``model`` as entries at ``planes``.

    Raises
    ------
    ConfigError
        A plane outside the rotor (naming the configuration's key).
    ModelError
        The model is not a free-free axisymmetric rotor, or has fewer modes.
    """
    p = plane(model)
    body = rigid(p)
    sense = -1.0 if flip else 1.0
    ends = sorted(sense * (float(z) - body.cog) for z in (p.z[0], p.z[-1]))
    positions = (*planes.actuator, *planes.sensor)
    for key, pos in zip(PLANE_KEYS, positions, strict=True):
        if not ends[0] <= pos <= ends[1]:
            raise ConfigError(
                planes.source,
                key,
                f"{pos:g} m is outside the FE rotor, whose ends are at {ends[0]:.6g} and "
                f"{ends[1]:.6g} m from its COG",
            )
    mass = body.mass if modal_mass is None else modal_mass
    found = modes(p, count, mass)
    modelled = bool(np.any(model.damping != 0))
    entries, zeros = [], []
    for m in found:
        # the end at the configuration's negative side moves positively
        sign = 1.0 if displacement(p, m.shape, body.cog + sense * ends[0]) >= 0 else -1.0
        at = [sign * displacement(p, m.shape, body.cog + sense * pos) for pos in positions]
        entries.append(
            BendingMode(
                frequency_hz=m.frequency_hz,
                damping=m.damping if modelled else DEFAULT_DAMPING,
                modal_mass=mass,
                actuator=(at[0], at[1]),
                sensor=(at[2], at[3]),
                gyroscopic=m.gyroscopic,
            )
        )
        zeros.append(tuple(sorted(sense * (z - body.cog) for z in nodes(p, m.shape))))
    return Conversion(body, sense, (ends[0], ends[1]), tuple(entries), tuple(zeros), modelled)


def _num(x: float) -> str:
    """A TOML float with :data:`DIGITS` significant digits."""
    text = f"{x:.{DIGITS}g}"
    return text if any(c in text for c in ".e") else text + ".0"


def _pair(v: tuple[float, float]) -> str:
    return f"[{_num(v[0])}, {_num(v[1])}]"


def describe(conv: Conversion, planes: Planes) -> tuple[str, ...]:
    """Comment lines: the rigid body, the axial mapping, the planes and each mode's nodes."""
    b = conv.rigid
    where = "cog - position (flipped axis)" if conv.sense < 0 else "cog + position"
    lines = [
        f"FE rotor as a rigid body: mass {b.mass:.6g} kg, Ip {b.Ip:.6g} kg m^2, Ie about its "
        f"COG {b.Ie:.6g} kg m^2",
        f"axial origin: the FE rotor's COG, at z = {b.cog:.6g} m in the model; a plane at "
        f"`position` from the COG is at z = {where}",
        f"the rotor spans {conv.ends[0]:.6g} ... {conv.ends[1]:.6g} m from its COG; planes "
        f"({planes.source}): actuator A {planes.actuator[0]:g}, B {planes.actuator[1]:g}, "
        f"sensor A {planes.sensor[0]:g}, B {planes.sensor[1]:g} m",
        "damping: from the model's damping matrix"
        if conv.modelled_damping
        else f"damping: {DEFAULT_DAMPING} (the model has none)",
    ]
    for k, (e, zeros) in enumerate(zip(conv.entries, conv.nodes, strict=True), start=1):
        at = ", ".join(f"{round(z, 9) + 0.0:.4g}" for z in zeros)  # 1 nm: no -0, no 1e-13
        lines.append(f"bending mode {k}: {e.frequency_hz:.6g} Hz, nodes at {at} m from the COG")
    return tuple(lines)


def compare(body: Rigid, mass: float, Ie: float, Ip: float) -> tuple[str, ...]:
    """The configuration's ``[rotor]`` values that differ from the FE rotor's by > 1 %."""
    out = []
    for key, fe, cfg in (("mass", body.mass, mass), ("Ie", body.Ie, Ie), ("Ip", body.Ip, Ip)):
        if abs(fe - cfg) > 0.01 * abs(cfg):
            out.append(
                f"rotor.{key} = {cfg:g} differs from the FE rotor's {fe:.6g} by "
                f"{100 * (fe - cfg) / cfg:+.1f} %"
            )
    return tuple(out)


def toml_text(entries: Sequence[BendingMode], comments: Sequence[str]) -> str:
    """The ``[[bending]]`` tables, ready to paste into a configuration, after ``comments``."""
    out = [f"# {line}" if line else "#" for line in comments]
    for e in entries:
        out += [
            "",
            "[[bending]]",
            f"frequency_hz = {_num(e.frequency_hz)}",
            f"damping = {_num(e.damping)}",
            f"modal_mass = {_num(e.modal_mass)}",
            f"actuator = {_pair(e.actuator)}",
            f"sensor = {_pair(e.sensor)}",
            f"gyroscopic = {_num(e.gyroscopic)}",
        ]
    return "\n".join(out) + "\n"
