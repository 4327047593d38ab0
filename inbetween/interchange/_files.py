"""Reading another tool's file without letting it hurt the machine: regular files only, a
size limit read as a limit (never ``read()`` to the end of a device), and a file a glTF
document names resolved inside the document's own folder.

A file handed to ``inbetween import`` may come from anywhere. ``/dev/zero`` (or a link to
it) never ends, a FIFO never answers, and a glTF ``uri`` of ``/etc/passwd`` or
``../../secret`` would read outside the folder the user pointed at; each is one
:class:`~inbetween.planner.PlannerError` line naming the file, the element, the value and
the limit.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path, PurePosixPath
from urllib.parse import unquote

from inbetween.planner import PlannerError

__all__ = ["read_limited", "resolve_inside"]


def _open_regular(path: Path, where: str) -> tuple[int, int]:
    """``(file descriptor, size in bytes)`` of a regular file opened for reading."""
    try:
        # O_NONBLOCK: opening a FIFO for reading must not wait for a writer; the fstat below
        # refuses it (and any device) before a byte is read.
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise PlannerError(f"{where}: no such file") from None
    except OSError as e:
        raise PlannerError(f"{where}: cannot read: {e.strerror or e}") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise PlannerError(f"{where}: not a regular file (a device, FIFO or folder); "
                           "only files are read")
    return fd, int(info.st_size)


def read_limited(path: Path, limit_bytes: int, where: str, *,
                 exact_bytes: int | None = None) -> bytes:
    """The bytes of a regular file, at most ``limit_bytes`` of them.

    Args:
        path: the file.
        limit_bytes: the most it may hold; a larger file is refused (one line, the size and
            the limit) before it is read.
        where: what messages call it (the file, or ``"<file>: buffers[0] uri 'x.bin'"``).
        exact_bytes: read only this many bytes from the start (a glTF buffer's
            ``byteLength``); a file with fewer is refused, the rest of a longer one unread.

    Returns:
        The bytes read.

    Raises:
        PlannerError: no such file, not readable, not a regular file, larger than the
            limit, or shorter than ``exact_bytes``.
    """
    fd, size = _open_regular(path, where)
    try:
        want = size if exact_bytes is None else exact_bytes
        if want > limit_bytes:
            raise PlannerError(f"{where}: {want} bytes, more than the limit of {limit_bytes}")
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(want)
    except OSError as e:
        raise PlannerError(f"{where}: cannot read: {e.strerror or e}") from None
    finally:
        os.close(fd)
    if exact_bytes is not None and len(data) < exact_bytes:
        raise PlannerError(f"{where}: holds {len(data)} bytes, fewer than the {exact_bytes} "
                           "its byteLength declares")
    return data


def resolve_inside(folder: Path, uri: str, where: str) -> Path:
    """The file a glTF ``uri`` (a relative URI reference, spec §3.9.1) names inside ``folder``.

    Args:
        folder: the folder of the document that names it.
        uri: the URI as written (percent-encoded).
        where: what messages call the element (``"<file>: buffers[0].uri"``).

    Returns:
        The resolved path (links followed), inside ``folder``.

    Raises:
        PlannerError: an absolute path, a URI with a scheme (``file:``, ``http:``), a ``..``
            step, or a path whose links lead outside ``folder``.
    """
    text = unquote(uri)
    shown = uri if len(uri) <= 80 else uri[:77] + "..."
    scheme = text.split(":", 1)[0] if ":" in text else ""
    if text.startswith(("/", "\\")) or (scheme and "/" not in scheme and "\\" not in scheme):
        raise PlannerError(f"{where} {shown!r}: an absolute path or URI; a buffer is read "
                           "only from a file beside the document (a relative path) or a "
                           "data: URI")
    parts = PurePosixPath(text.replace("\\", "/")).parts
    if ".." in parts or "\0" in text:
        raise PlannerError(f"{where} {shown!r}: leaves the document's folder ('..'); a buffer "
                           "is read only from the document's folder")
    base = folder.resolve()
    target = (base / Path(*parts)).resolve() if parts else base
    if not target.is_relative_to(base):
        raise PlannerError(f"{where} {shown!r}: a link that leads outside the document's "
                           f"folder (to {target}); a buffer is read only from its folder")
    return target
