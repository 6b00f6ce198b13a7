"""Reading a regular file boundedly: never more than a limit, never a FIFO or a device.

The file is opened without blocking (a FIFO opens at once) and checked on the
open descriptor, so what is checked is what is read: a FIFO would block, a
device never end, a file larger than the limit is not read past it. Shared by
the scenario loader and the map importer, which each word the errors their own way.
"""

from __future__ import annotations

import os
import stat


class NotRegularFileError(OSError):
    """The path names something other than a regular file or a folder (a FIFO, a device)."""


def read_regular_file(path: str | os.PathLike[str], limit: int) -> tuple[bytes, int]:
    """At most ``limit + 1`` bytes of the regular file at ``path``, and its size in bytes.

    More than ``limit`` bytes returned means the file is too large (it was not read
    past that); the size is the file's own, taken after reading. Raises
    IsADirectoryError for a folder, :class:`NotRegularFileError` for anything
    else that is not a regular file (catch both before OSError), and what
    ``os.open`` raises otherwise: FileNotFoundError or another OSError, ValueError
    for a name containing a NUL.
    """
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with open(fd, "rb") as stream:
        mode = os.fstat(fd).st_mode
        if stat.S_ISDIR(mode):
            raise IsADirectoryError
        if not stat.S_ISREG(mode):
            raise NotRegularFileError
        data = stream.read(limit + 1)
        return data, os.fstat(fd).st_size
