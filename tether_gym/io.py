"""Atomic file writes: a file either keeps its old content or has the whole new one.

Every writer puts the data in a temporary file in the *same* directory (so that the final
``os.replace`` is a rename on one file system, which POSIX makes atomic), flushes it to disk and
then renames it over the target.  An interrupted run therefore never leaves a half-written
``model.zip``, ``config.yaml`` or ``episode.rrd`` behind: at worst a ``.<name>.*.tmp`` file,
which the next write does not read.

``atomic_path`` is for libraries that write a file themselves given a path (SB3's
``model.save``, ``VecNormalize.save``, rerun's ``RecordingStream.save``); the temporary name keeps
the target's suffix, because some of them add one when it is missing (SB3 appends ``.zip``).
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_json", "atomic_write_text",
           "atomic_write_yaml"]


def _default_file_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


_FILE_MODE = _default_file_mode()


def _fsync_file(path: Path) -> None:
    with open(path, "rb") as f:
        os.fsync(f.fileno())


def _fsync_dir(directory: Path) -> None:
    # makes the rename itself durable; not every platform can open a directory
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on a clean exit it replaces ``path``.

    The temporary file has the same suffix as ``path``. If the body raises, the temporary file
    is removed and ``path`` is left as it was.

    >>> with atomic_path("run/model.zip") as tmp:   # doctest: +SKIP
    ...     model.save(tmp)
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".tmp{target.suffix}",
                                dir=target.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        if not tmp.exists():
            raise FileNotFoundError(f"nothing was written to the temporary file {tmp} for "
                                    f"{target}")
        os.chmod(tmp, _FILE_MODE)  # mkstemp makes 0600; the result is an ordinary file
        _fsync_file(tmp)
        os.replace(tmp, target)
        _fsync_dir(target.parent)
    finally:
        if tmp.exists():
            tmp.unlink()


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented JSON (with a final newline) to ``path`` atomically."""
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False) + "\n")


def atomic_write_yaml(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as block-style YAML (``yaml.safe_dump``, keys in order) atomically."""
    return atomic_write_text(path, yaml.safe_dump(obj, sort_keys=False))
