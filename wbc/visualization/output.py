"""Output files: check early that a path can be written, so a long run does not fail at the end."""

from __future__ import annotations

import os
from pathlib import Path

from ..exceptions import WbcError


class OutputNotWritable(WbcError, PermissionError):
    """An output file cannot be written.

    Attributes:
        path: The file asked for.
        reason: Why it cannot be written.
    """

    def __init__(self, path: str | os.PathLike[str], reason: str) -> None:
        self.path = str(path)
        self.reason = reason
        super().__init__(f"cannot write {self.path}: {reason}")


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Return ``path`` as a Path after checking that the file can be created or replaced.

    Call it before a simulation starts (``record_html`` and the plot functions call it
    before doing any work). Nothing is written: the check looks at the folder.

    Raises:
        OutputNotWritable: The folder does not exist or is not writable, or ``path`` is a
            folder or a read-only file.
    """
    p = Path(path).expanduser()
    if p.is_dir():
        raise OutputNotWritable(p, "it is a directory")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise OutputNotWritable(p, f"the folder {folder} does not exist")
    if p.exists():
        if not os.access(p, os.W_OK):
            raise OutputNotWritable(p, "the file is read-only")
    elif not os.access(folder, os.W_OK | os.X_OK):
        raise OutputNotWritable(p, f"the folder {folder} is not writable")
    return p
