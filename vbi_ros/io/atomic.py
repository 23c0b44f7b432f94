"""Atomic file writing: write to a temporary file beside the target, then rename.

A failed or interrupted write never leaves a half-written output behind.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from vbi_ros.errors import OutputError


def check_writable_dir(path: Path) -> None:
    """Raise :class:`OutputError` unless ``path``'s folder exists and is writable."""
    folder = path.resolve().parent
    if not folder.is_dir():
        raise OutputError(f"{path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise OutputError(f"{path}: the folder {folder} is not writable")


@contextmanager
def atomic_path(path: Path, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path in ``path``'s folder; on success it replaces ``path``."""
    check_writable_dir(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix or path.suffix,
                               dir=path.resolve().parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def write_atomic(path: Path, writer: Callable[[Path], None], suffix: str = "") -> None:
    """Call ``writer(tmp_path)`` and move the result to ``path`` atomically."""
    try:
        with atomic_path(path, suffix) as tmp:
            writer(tmp)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write ({exc.strerror or exc})") from None


def write_json_atomic(path: str | Path, document: object) -> None:
    """Write ``document`` as indented JSON (sorted keys) to ``path``, atomically."""
    import json

    target = Path(path)
    with atomic_path(target) as tmp:
        tmp.write_text(json.dumps(document, indent=1, sort_keys=True), encoding="utf-8")
