"""Write-to-temporary-then-replace, the one way files of a run are rewritten (docs/design.md, "Runs").

The new content goes to a uniquely named temporary file in the target's directory, is fsync'ed, and
is moved over the target with ``os.replace``: a crash leaves the old file or the new one, never a
torn one, and a failure removes the temporary file before the error propagates. A process killed
mid-write (SIGKILL, power loss) cannot remove it: :func:`leftover_temporaries` finds such files
(``.NAME.XXXXXXXX.tmp`` beside ``NAME``) so that the next writer of the directory removes them.
"""

from __future__ import annotations

import functools
import json
import os
import re
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any

TEMP_SUFFIX = ".tmp"
_LEFTOVER = re.compile(r"\.(?P<target>.+)\.[a-z0-9_]{8}" + re.escape(TEMP_SUFFIX))  # mkstemp's 8 random characters


def named(err: BaseException, path: str | os.PathLike[str]) -> BaseException:
    """``err``, or for an OSError without a file name (a write or fsync on a full disk) the same one naming ``path``."""
    if isinstance(err, OSError) and err.filename is None and err.errno is not None:
        return type(err)(err.errno, err.strerror or str(err), os.fspath(path))
    return err


@contextmanager
def naming(path: str | os.PathLike[str]) -> Iterator[None]:
    """Re-raise an OSError without a file name as one naming ``path`` (:func:`named`)."""
    try:
        yield
    except OSError as err:
        if named(err, path) is err:
            raise
        raise named(err, path) from err


@functools.cache
def _umask() -> int:
    """The process's umask, read once (by setting it and putting it back, the only portable way: once, so
    that no other thread's file is created in the moment between)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def replace_atomically(path: str | os.PathLike[str], write: Callable[[IO[bytes]], Any]) -> Path:
    """Call ``write(file)`` on a temporary file beside ``path``, then move it over ``path`` (an OSError names it).
    The file gets the mode ``open()`` would give a new file (0666 less the umask), not mkstemp's private 0600,
    so that a shared results directory stays readable to the colleagues the umask allows."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TEMP_SUFFIX, dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException as err:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if named(err, path) is err:
            raise
        raise named(err, path) from err
    return path


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Replace ``path`` by ``data`` atomically."""
    return replace_atomically(path, lambda f: f.write(data))


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Replace ``path`` by ``text`` (UTF-8) atomically."""
    return write_bytes(path, text.encode("utf-8"))


def write_json(path: str | os.PathLike[str], obj: Any, *, sort_keys: bool = True, allow_nan: bool = True) -> Path:
    """Replace ``path`` by ``obj`` as indented JSON; ``allow_nan=False`` refuses NaN and infinities."""
    return write_text(path, json.dumps(obj, indent=2, sort_keys=sort_keys, allow_nan=allow_nan) + "\n")


def leftover_temporaries(directory: str | os.PathLike[str]) -> list[Path]:
    """The temporary files of :func:`replace_atomically` in ``directory`` (left by a killed writer), sorted."""
    directory = Path(directory)
    if not directory.is_dir():
        return []
    return sorted(p for p in directory.iterdir() if _LEFTOVER.fullmatch(p.name) and p.is_file())


def remove_leftover_temporaries(directory: str | os.PathLike[str]) -> list[str]:
    """Remove :func:`leftover_temporaries` (only the writer of ``directory`` may: call it holding its lock);
    returns their names."""
    names = []
    for path in leftover_temporaries(directory):
        path.unlink(missing_ok=True)
        names.append(path.name)
    return names
