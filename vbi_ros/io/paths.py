"""Output file names made from names inside input files (a scenario's ``name``...).

A name read from a file must not choose where the output goes: :func:`named_output` keeps
the file in the output folder whatever the name holds (``/abs/path``, ``../x``, a folder).
"""

from __future__ import annotations

from pathlib import Path

from vbi_ros.errors import OutputError, shown


def named_output(name: str, suffix: str, folder: Path | None = None, field: str = "name") -> Path:
    """``folder / (name + suffix)`` (``folder`` default: the current folder), refused with an
    :class:`OutputError` naming ``field`` unless it is a plain file directly in ``folder``."""
    base = Path.cwd() if folder is None else folder
    file_name = f"{name}{suffix}"
    candidate = base / file_name
    plain = (bool(name.strip()) and Path(file_name).name == file_name and name not in (".", "..")
             and "\\" not in name and "\0" not in name)
    if not plain or candidate.resolve().parent != base.resolve():
        raise OutputError(f"{field} = {shown(name)}: cannot name an output file in {base} "
                          "(it must be a plain file name, without folders); give the output "
                          "file with -o")
    return candidate
