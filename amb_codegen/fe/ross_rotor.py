"""ROSS's side of ``amb-codegen bending``: a rotor saved by ROSS -> its free-free FE matrices.

Run as ``python -m amb_codegen.fe.ross_rotor ROTOR_FILE OUT_NPZ`` by
:func:`amb_codegen.fe.source.read_ross`, in a process of its own, because

- importing ROSS (``ross-rotordynamics``, the optional extra ``amb-codegen[ross]``) costs
  about 7 s of CPU (CoolProp and python-control, which its seals and bearings import): no
  module the command line imports may import it;
- ROSS's dependency ccp loads, at import, any shared library it finds in the current folder
  (it searches it for REFPROP's): this process runs in an empty temporary folder.

This is the only module of the package that imports ROSS; no other module imports this one.
The rotor is loaded with ``ross.Rotor.load`` (a ``.toml`` or ``.json`` file written by
``Rotor.save``), and rebuilt from its shaft elements and disks only: bearings, seals and point
masses (ROSS's supports) are left out, which makes it free-free. Its matrices M0, K0, C0, G0
(ROSS assembles them without bearings) are restricted to the lateral degrees of freedom of the
nodes, in :class:`~amb_codegen.fe.freefree.FreeFree`'s order, and written with the node
positions (ROSS's: from the shaft's left end) to OUT_NPZ, with the notes (ROSS's warnings,
what was left out). Errors: one ``error:`` line on stderr, exit 2 (the file), 3 (no ROSS).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from amb_codegen.fe.freefree import FreeFree

with warnings.catch_warnings():
    # ccp's warning at import that REFPROP is not configured (it uses CoolProp then; the
    # rotor's matrices need neither)
    warnings.simplefilter("ignore")
    try:
        import ross
    except ModuleNotFoundError:  # the optional extra is not installed
        ross = None

#: Exit status for a file ROSS cannot read or that holds no rotor, and for ROSS missing.
BAD_FILE, NO_ROSS = 2, 3
#: The lateral degrees of freedom, in FreeFree's order, as ROSS names them.
LATERAL = ("x", "beta", "y", "alpha")


def free_free(rotor: Any) -> tuple[FreeFree, tuple[str, ...]]:
    """The shaft and disks of a ROSS ``Rotor`` as a :class:`FreeFree`, and what was left out."""
    shaft = rotor.shaft_elements
    free = ross.Rotor(shaft, rotor.disk_elements)
    index: dict[tuple[str, int], int] = {}
    for el in free.shaft_elements:
        for key, dof in el.dof_global_index.items():
            name, node = key.rsplit("_", 1)
            index[(name, int(node))] = int(dof)
    dofs = [index[(name, node)] for name in LATERAL for node in free.nodes]
    sub = np.ix_(dofs, dofs)
    model = FreeFree(
        z=np.asarray(free.nodes_pos, dtype=float),
        mass=np.asarray(free.M0[sub], dtype=float),
        stiffness=np.asarray(free.K0[sub], dtype=float),
        damping=np.asarray(free.C0[sub], dtype=float),
        gyroscopic=np.asarray(free.G0[sub], dtype=float),
    )
    bearings = [b for b in rotor.bearing_elements if not isinstance(b, ross.SealElement)]
    seals = len(rotor.bearing_elements) - len(bearings)
    kept = f"{len(shaft)} shaft elements, {len(rotor.disk_elements)} disks, {len(free.nodes)} nodes"
    left = (
        f"{len(bearings)} bearings, {seals} seals and {len(rotor.point_mass_elements)} point "
        "masses left out (free-free)"
    )
    return model, (f"ROSS {ross.__version__}: {kept}; {left}",)


def _fail(status: int, why: str) -> None:
    print(f"error: {why}", file=sys.stderr)
    sys.exit(status)


def main(argv: list[str]) -> None:
    """Load ``argv[0]`` with ROSS and write its free-free model to ``argv[1]`` (npz)."""
    if ross is None:
        _fail(
            NO_ROSS,
            "ROSS is not installed; install the extra: pip install 'amb-codegen[ross]'",
        )
    if len(argv) != 2:
        _fail(BAD_FILE, "usage: python -m amb_codegen.fe.ross_rotor ROTOR_FILE OUT_NPZ")
    src, out = Path(argv[0]), Path(argv[1])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rotor = ross.Rotor.load(src)
        except Exception as exc:  # ROSS's own errors on a file it cannot read: one line
            _fail(BAD_FILE, f"ROSS cannot load it as a rotor ({type(exc).__name__}: {exc})")
    seen = tuple(dict.fromkeys(str(w.message).splitlines()[0] for w in caught))
    if not rotor.shaft_elements:
        _fail(BAD_FILE, "the rotor has no shaft elements")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pandas' notices from inside ROSS's assembly
        model, notes = free_free(rotor)
    np.savez(
        out,
        z=model.z,
        mass=model.mass,
        stiffness=model.stiffness,
        damping=model.damping,
        gyroscopic=model.gyroscopic,
        notes=np.array(notes + tuple(f"ROSS: {w}" for w in seen), dtype=str),
    )


if __name__ == "__main__":
    main(sys.argv[1:])
