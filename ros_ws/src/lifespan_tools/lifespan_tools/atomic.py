"""
Atomic file writes: a reader sees the old file or the new one, never a part of either.

The data goes to a temporary file in the same folder, is flushed and fsynced, renamed
over the target (``os.replace`` is atomic on POSIX), and the folder is fsynced so the
rename itself survives a power cut. A writer killed at any moment leaves at most a stray
``*.tmp`` file beside the target, which the next write does not reuse.
"""

import os
import pathlib
import tempfile
from typing import BinaryIO, Callable, Union

Writer = Callable[[BinaryIO], None]


def atomic_write(path: Union[str, pathlib.Path], data: Union[bytes, str, Writer]) -> None:
    """
    Write ``data`` to ``path`` atomically.

    :param path: the target file; its folder is created if needed.
    :param data: bytes, text (written as UTF-8), or a function that writes to the open
        binary file it is given (e.g. ``lambda fh: numpy.savez(fh, ...)``).
    """
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + '.', suffix='.tmp')
    try:
        with os.fdopen(fd, 'wb') as fh:
            if callable(data):
                data(fh)
            else:
                fh.write(data.encode() if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        fsync_dir(path.parent)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def fsync_dir(folder: Union[str, pathlib.Path]) -> None:
    """Flush a folder's entries (a rename or a new file in it) to disk."""
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
