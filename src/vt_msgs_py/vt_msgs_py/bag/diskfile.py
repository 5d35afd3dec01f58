"""The file a :class:`~vt_msgs_py.bag.BagWriter` writes: unbuffered, so a failed write can be undone.

With a buffered file, a chunk that fails to reach a full disk stays in the buffer, and closing
the file writes it again, after the part of it that did get written: should space free up in
between, the file gets a corrupt record in its middle. Here every write goes straight to the OS
(the writer writes whole chunks, so that costs nothing), the offset of what was written is
known exactly, and :meth:`DiskFile.truncate` cuts a failed chunk off, leaving the file ending
after its last complete chunk: what readers take for a crashed recording, and read.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

from vt_msgs_py.errors import BagError

_LOG = logging.getLogger('vt.bag.writer')


class DiskFile:
    """A new file opened for writing, unbuffered (the subset of a binary stream the MCAP writer uses).

    :param path: the file to create; it must not exist.
    :raises OSError: it exists, or cannot be created.
    """

    def __init__(self, path: Path) -> None:
        self.name = str(path)
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, 'O_BINARY', 0), 0o666)
        self._offset = 0
        self.closed = False

    def write(self, data: bytes | bytearray | memoryview) -> int:
        """Write all of ``data`` (the OS may take it in parts); on an error, what was written stays counted.

        :raises OSError: the OS refused the rest (disk full, file size limit, I/O error).
        """
        with memoryview(data) as view:
            size = view.nbytes
            done = 0
            try:
                while done < size:
                    done += os.write(self._fd, view[done:])
            finally:
                self._offset += done
        return size

    def tell(self) -> int:
        """Bytes written so far (the file offset)."""
        return self._offset

    def flush(self) -> None:
        """Nothing to do: nothing is buffered here."""

    def fileno(self) -> int:
        return self._fd

    def truncate(self, size: int) -> None:
        """Cut the file to ``size`` bytes and continue writing from there."""
        os.ftruncate(self._fd, size)
        os.lseek(self._fd, size, os.SEEK_SET)
        self._offset = size

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            os.close(self._fd)


class SavedFile:
    """A bag's :class:`DiskFile` with what of it the OS has taken, chunk by chunk, and the cut back
    to that when the disk refuses more.

    :ivar saved: messages in the chunks the OS has taken.
    :ivar good_end: file offset after the last of those chunks.
    :ivar failure: set once the disk failed (the file is closed after its last good chunk).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.file = DiskFile(path)
        self.saved = 0
        self.good_end = 0
        self.failure: BagError | None = None

    def kept(self, messages: int = 0) -> None:
        """Everything written so far is in the file (plus ``messages`` more messages)."""
        self.saved += messages
        self.good_end = self.file.tell()

    def fail(self, what: str, exc: OSError) -> BagError:
        """The disk refused ``what``: cut the file after its last good chunk and close it.

        The file then reads as a crashed recording (every chunk before the failure, one truncation
        warning); no ``metadata.yaml`` is written. Nothing more can be written to the bag.
        """
        self.failure = BagError(
            f'{self.path}: byte {self.good_end}: cannot write {what}: {exc.strerror or exc}; the file '
            f'keeps the {self.saved} message(s) before that byte (no metadata.yaml)'
        )
        try:
            self.file.truncate(self.good_end)
        except OSError as cut:  # the file still reads up to the failed chunk, which reads as truncated
            _LOG.warning('%s: cannot cut off the failed chunk at byte %d: %s', self.path, self.good_end,
                         cut.strerror)
        finally:
            self.file.close()
        return self.failure
