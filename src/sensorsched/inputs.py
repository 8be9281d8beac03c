"""Files a spec reads (a GeoJSON route, a table of points): read safely, and known by their content.

:func:`read_input` is how a component reads a file its parameters name. It never waits and never reads
without bound, whatever the name points at:

- only a regular file is read, after following symbolic links: a FIFO that nobody writes, a device such
  as ``/dev/zero``, a socket or a folder is refused by name before anything is opened;
- the file is opened without blocking (``O_NONBLOCK``: a FIFO put in its place between the check and the
  open is refused, not waited for) and checked again once open;
- at most :data:`MAX_INPUT_BYTES` bytes are read: a larger file is refused with its size.

:func:`input_digest` is the SHA-256 of the same bytes. A run records the digest of every file its spec
reads (``spec.resolved.yaml``, ``inputs``) and counts them in the spec's digest, so a results folder of a
spec whose files have since changed is refused by file name rather than resumed into a mix of both.
"""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

__all__ = ["MAX_INPUT_BYTES", "read_input", "input_digest"]

#: the largest file a spec may read, in bytes (a route or a point table is kilobytes to a few megabytes)
MAX_INPUT_BYTES = 64 * 1024 * 1024

_KINDS = ((stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
          (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"), (stat.S_ISDIR, "a folder"))


def _kind(mode: int) -> str:
    return next((what for test, what in _KINDS if test(mode)), "not a regular file")


def read_input(path: str | os.PathLike[str], *, limit: int = MAX_INPUT_BYTES) -> bytes:
    """The bytes of the regular file ``path`` (symbolic links followed), at most ``limit`` of them.

    Raises
    ------
    ValueError
        With a one-line reason naming the file: it does not exist or cannot be read, it is not a regular
        file (and what it is), or it is larger than ``limit`` bytes.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as e:
        raise ValueError(f"cannot read {str(p)!r}: {e.strerror or e}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{str(p)!r} is {_kind(st.st_mode)}, not a regular file")
    if st.st_size > limit:
        raise ValueError(f"{str(p)!r} is {st.st_size:,} bytes, above the limit of {limit:,} for a file a spec reads")
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as e:
        raise ValueError(f"cannot read {str(p)!r}: {e.strerror or e}") from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):  # swapped between the check and the open
            raise ValueError(f"{str(p)!r} is {_kind(mode)}, not a regular file")
        chunks, total = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:  # it grew since the check
                raise ValueError(f"{str(p)!r} is over {limit:,} bytes, the limit for a file a spec reads")
    except OSError as e:
        raise ValueError(f"cannot read {str(p)!r}: {e.strerror or e}") from None
    finally:
        os.close(fd)
    return b"".join(chunks)


def input_digest(path: str | os.PathLike[str]) -> str:
    """SHA-256 (hex) of the bytes :func:`read_input` gives for ``path``; raises as it does."""
    return hashlib.sha256(read_input(path)).hexdigest()
