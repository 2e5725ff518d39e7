"""A rotor file saved by ROSS -> :class:`~amb_codegen.fe.freefree.FreeFree`, through ROSS in a
process of its own (:mod:`amb_codegen.fe.ross_rotor` says why), so that nothing the command
line imports imports ROSS, the optional extra."""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from amb_codegen.errors import AmbError, ConfigError
from amb_codegen.fe.freefree import FreeFree

#: The module run in the child process, and its exit status when ROSS is missing.
CHILD = "amb_codegen.fe.ross_rotor"
NO_ROSS = 3
#: The suffixes ``ross.Rotor.save`` writes.
SUFFIXES = (".toml", ".json")


class MissingExtra(AmbError):
    """ROSS, the optional extra, is not installed (exit 2)."""

    exit_code = 2


def read_ross(path: Path) -> tuple[FreeFree, tuple[str, ...]]:
    """The free-free model of the ROSS rotor saved in ``path`` and the notes on it.

    Raises
    ------
    ConfigError
        ``path`` is missing, not a ``.toml``/``.json`` file, or ROSS cannot read it as a rotor.
    MissingExtra
        ROSS is not installed.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(str(path), "", "no such file")
    if path.suffix.lower() not in SUFFIXES:
        raise ConfigError(str(path), "", "not a ROSS rotor file (Rotor.save writes .toml or .json)")
    with tempfile.TemporaryDirectory(prefix="amb-codegen-ross.") as tmp:
        out = Path(tmp) / "rotor.npz"
        try:
            subprocess.run(
                [sys.executable, "-m", CHILD, str(path.resolve()), str(out)],
                cwd=tmp,
                check=True,
                capture_output=True,
                text=True,
            )
        except subprocess.CalledProcessError as exc:
            lines = [ln for ln in exc.stderr.splitlines() if ln.strip()]
            errors = [ln.removeprefix("error: ") for ln in lines if ln.startswith("error: ")]
            why = errors[-1] if errors else f"ROSS failed: {lines[-1] if lines else exc}"
            if exc.returncode == NO_ROSS:
                raise MissingExtra(why) from None
            raise ConfigError(str(path), "", why) from None
        with np.load(out, allow_pickle=False) as data:
            model = FreeFree(
                z=data["z"],
                mass=data["mass"],
                stiffness=data["stiffness"],
                damping=data["damping"],
                gyroscopic=data["gyroscopic"],
            )
            notes = tuple(str(n) for n in data["notes"])
    return model, notes
