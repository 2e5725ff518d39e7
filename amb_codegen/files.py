"""Output files: a file or a whole folder appears complete or not at all.

:func:`write_output` is how the commands write their folder (``build -o``, ``report -o``): it
refuses a non-empty folder it did not write, replaces only its own files in an earlier output
of the same command, and leaves any file a user added there untouched. It recognises its
folders by the index :data:`STAMP` it writes into each, listing the files it wrote with their
SHA-256: a file changed since it was written is never overwritten (the command refuses).
Permissions follow the umask, like any file a program creates.
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path, PurePosixPath

from amb_codegen.errors import AmbError

#: The index ``write_output`` keeps in every folder it writes: the command and its files.
STAMP = ".amb-codegen.json"
#: Prefix of the staging folders ``write_output`` uses inside an existing output folder.
_STAGING = ".amb-codegen."


class OutputError(AmbError):
    """The output could not be written (exit 2); the previous output is left as it was."""

    exit_code = 2


def _umask() -> int:
    """The process's umask (read by setting it and setting it back)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _fail(path: Path, exc: OSError) -> OutputError:
    return OutputError(f"{path}: cannot write: {exc.strerror or exc}")


def check_file(path: Path) -> None:
    """Fail now if :func:`write_file` would refuse ``path`` (before a long computation).

    Raises
    ------
    OutputError
        ``path`` is a folder, or its folder does not exist.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise OutputError(f"{path}: is a folder; give a file name")
    if parent.exists() and not parent.is_dir():
        raise OutputError(f"{path}: cannot write: {parent} is not a folder")
    if not parent.is_dir():
        raise OutputError(f"{path}: folder {parent} does not exist; nothing written")
    _probe(parent, path)


def check_json_file(path: Path) -> None:
    """:func:`check_file`, and an existing ``path`` must be a JSON document (an earlier
    ``--json`` output): ``design --json my.toml``, read as "the design of my.toml as JSON",
    would otherwise put the JSON over the user's configuration.

    Raises
    ------
    OutputError
        As :func:`check_file`, or ``path`` exists and does not hold a JSON document.
    """
    path = Path(path)
    check_file(path)
    if path.is_file():
        try:
            json.loads(path.read_bytes())
        except (ValueError, UnicodeDecodeError):
            raise OutputError(
                f"{path}: exists and is not a JSON document (a configuration?); nothing "
                "written: give --json a new file, an earlier --json output, or - for stdout "
                "(the configuration is the first argument: design CONFIG --json FILE)"
            ) from None


def write_file(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    The folder must exist: a mistyped path is an error, not a new tree of folders.
    """
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    check_file(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=parent)
        try:
            os.fchmod(fd, 0o666 & ~_umask())
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as exc:
        raise _fail(path, exc) from None


def write_tree(out_dir: Path, files: Mapping[str, bytes]) -> None:
    """Replace folder ``out_dir`` by exactly ``files`` (relative path -> content), atomically.

    Everything is written into a temporary sibling folder first; only then is the old folder
    moved aside and the new one renamed into place. After any failure ``out_dir`` is as it was.
    For the commands' output folders use :func:`write_output`, which keeps users' files.
    """
    out_dir = Path(out_dir)
    parent = out_dir.parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.new.", dir=parent))
        os.chmod(tmp, 0o777 & ~_umask())
    except OSError as exc:
        raise _fail(out_dir, exc) from None
    old: Path | None = None
    try:
        for rel, data in sorted(files.items()):
            target = tmp / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        if out_dir.exists():
            if not out_dir.is_dir():
                raise OutputError(f"{out_dir}: exists and is not a folder")
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old.", dir=parent))
            old.rmdir()
            os.replace(out_dir, old)
        os.replace(tmp, out_dir)
    except OSError as exc:
        if old is not None and not out_dir.exists():
            os.replace(old, out_dir)
            old = None
        shutil.rmtree(tmp, ignore_errors=True)
        raise _fail(out_dir, exc) from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _stamp(command: str, files: Mapping[str, bytes]) -> bytes:
    """The index: which command wrote the folder, and each file's SHA-256 as written."""
    doc = {
        "written_by": "amb-codegen",
        "command": command,
        "files": {name: _digest(files[name]) for name in sorted(files)},
    }
    return (json.dumps(doc, indent=2) + "\n").encode()


def _owned(out_dir: Path, command: str) -> set[str]:
    """The files an earlier ``command`` wrote to existing folder ``out_dir`` (may be empty).

    Raises
    ------
    OutputError
        ``out_dir`` is not a folder, or is neither empty nor an earlier output of ``command``.
    """
    if not out_dir.is_dir():
        raise OutputError(f"{out_dir}: exists and is not a folder; give a folder to -o")
    try:
        entries = [p.name for p in out_dir.iterdir() if not p.name.startswith(_STAGING)]
    except OSError as exc:
        raise OutputError(f"{out_dir}: cannot read: {exc.strerror or exc}") from None
    if not entries:
        return set()
    stamp = out_dir / STAMP
    try:
        doc = json.loads(stamp.read_text(encoding="utf-8"))
        ok = doc.get("written_by") == "amb-codegen" and isinstance(doc.get("files"), dict)
    except (OSError, ValueError, AttributeError):
        ok = False
    if not ok:
        raise OutputError(
            f"{out_dir}: not empty and not an earlier amb-codegen {command} output (no {STAMP}); "
            "nothing written: give -o a new or empty folder (or remove this one yourself)"
        )
    if doc.get("command") != command:
        raise OutputError(
            f"{out_dir}: is an amb-codegen {doc.get('command')} output, not a {command} output; "
            "nothing written: give -o another folder"
        )
    recorded = doc["files"]
    owned = {str(f) for f in recorded if _safe(str(f))}
    # every file the index lists, with the SHA-256 it was written with
    for rel in sorted(owned):
        path = out_dir / rel
        try:
            now = _digest(path.read_bytes()) if path.is_file() else None
        except OSError:
            now = None
        if now is not None and now != recorded[rel]:
            raise OutputError(
                f"{out_dir}: {rel} was changed since amb-codegen wrote it; nothing written: "
                "keep your version elsewhere (copy the firmware shell into your own project "
                "to adapt it) or delete the file to have it regenerated"
            )
    return owned


def _safe(rel: str) -> bool:
    """True for a plain relative path inside the folder (no ``..``, not absolute)."""
    p = PurePosixPath(rel)
    return bool(rel) and not p.is_absolute() and ".." not in p.parts


def check_output(out_dir: Path, command: str) -> None:
    """Fail now if :func:`write_output` would refuse ``out_dir`` (before a long computation).

    Raises
    ------
    OutputError
        See :func:`write_output`.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() or out_dir.is_symlink():
        _owned(out_dir, command)
    _probe(out_dir)


def _probe(out_dir: Path, label: Path | None = None) -> None:
    """Fail now if no folder can be made where ``out_dir`` is to be written: a temporary
    folder is made and removed in ``out_dir`` if it is a folder, else in its nearest
    existing ancestor (a read-only or special file system refuses only the first write).
    Errors name ``label`` (default ``out_dir``)."""
    shown = out_dir if label is None else label
    base = out_dir if out_dir.is_dir() else out_dir.parent
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise OutputError(f"{shown}: cannot write: {base} is not a folder")
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".amb-probe-", dir=base))
    except OSError as exc:
        raise _fail(shown, exc) from None


def write_output(out_dir: Path, files: Mapping[str, bytes], command: str) -> None:
    """Write the output folder of ``command``: ``files`` (relative path -> content) and the index.

    A new folder appears complete or not at all (:func:`write_tree`). An existing folder must be
    empty or an earlier output of the same ``command`` (it holds :data:`STAMP`): the files the
    earlier run wrote are replaced by ``files``, any other file is left untouched. The new files
    are written inside the folder first, then renamed into place; after a failure the folder is
    as it was.

    Raises
    ------
    OutputError
        ``out_dir`` is a file, a folder with other files that ``command`` did not write, a
        folder holding a file of another name where ``files`` needs it, or cannot be written.
    """
    out_dir = Path(out_dir)
    all_files = {**files, STAMP: _stamp(command, files)}
    if not (out_dir.exists() or out_dir.is_symlink()):
        write_tree(out_dir, all_files)
        return
    owned = _owned(out_dir, command) | {STAMP}
    for rel in all_files:
        if rel not in owned and _in_the_way(out_dir, rel):
            raise OutputError(
                f"{out_dir}: {rel} is in the way and was not written by amb-codegen; "
                "nothing written: move it or give -o another folder"
            )
    _replace(out_dir, all_files, owned)


def _in_the_way(out_dir: Path, rel: str) -> bool:
    """True when something not a folder occupies ``rel`` or one of its parent folders."""
    path = out_dir
    for part in PurePosixPath(rel).parts[:-1]:
        path = path / part
        if path.is_symlink() or (path.exists() and not path.is_dir()):
            return True
    target = out_dir / rel
    return target.exists() or target.is_symlink()


def _replace(out_dir: Path, files: Mapping[str, bytes], owned: set[str]) -> None:
    """Swap the ``owned`` files of ``out_dir`` for ``files``; undo everything on failure."""
    token = secrets.token_hex(4)
    new = out_dir / f"{_STAGING}new.{token}"
    old = out_dir / f"{_STAGING}old.{token}"
    moved: list[str] = []
    placed: list[str] = []
    made: list[Path] = []
    try:
        for d in (new, old):
            d.mkdir()
        for rel, data in sorted(files.items()):
            target = new / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        for rel in sorted(owned):
            src = out_dir / rel
            if src.is_file() or src.is_symlink():
                (old / rel).parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, old / rel)
                moved.append(rel)
        # the index last: until it is replaced the folder still names the earlier files
        for rel in sorted(files, key=lambda r: (r == STAMP, r)):
            dst = out_dir / rel
            for parent in reversed(dst.relative_to(out_dir).parents[:-1]):
                d = out_dir / parent
                if not d.exists():
                    d.mkdir()
                    made.append(d)
            os.replace(new / rel, dst)
            placed.append(rel)
    except OSError as exc:
        for rel in reversed(placed):
            (out_dir / rel).unlink(missing_ok=True)
        for rel in reversed(moved):
            os.replace(old / rel, out_dir / rel)
        for d in reversed(made):
            d.rmdir()  # empty again: it held only files placed above
        shutil.rmtree(new, ignore_errors=True)
        shutil.rmtree(old, ignore_errors=True)
        raise _fail(out_dir, exc) from None
    shutil.rmtree(new, ignore_errors=True)
    shutil.rmtree(old, ignore_errors=True)
    _prune(out_dir, owned - set(files))


def _prune(out_dir: Path, gone: set[str]) -> None:
    """Remove the folders that held only earlier files no longer written (if now empty)."""
    dirs = {out_dir / p for rel in gone for p in PurePosixPath(rel).parents[:-1]}
    for d in sorted(dirs, key=lambda p: len(p.parts), reverse=True):
        try:
            d.rmdir()
        except OSError:
            pass
