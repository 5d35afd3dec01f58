"""Errors of the dataset tools, all under :class:`~vt_msgs_py.errors.VtError`."""

from __future__ import annotations

from vt_msgs_py.errors import VtError


class DatasetError(VtError):
    """A recording cannot become a dataset episode; the message names the file and what is missing."""


class TableError(VtError):
    """A CSV input (Δ table, characterization trials) is malformed; names file, line and column."""

    def __init__(self, source: str, line: int, problem: str) -> None:
        self.source = source
        self.line = line
        super().__init__(f'{source}:{line}: {problem}' if line else f'{source}: {problem}')


class LayoutError(VtError):
    """A written dataset breaks the LeRobot v2.1 layout rules; carries every problem found."""

    def __init__(self, root: str, problems: list[str]) -> None:
        self.root = root
        self.problems = list(problems)
        shown = '\n  '.join(self.problems[:20])
        more = f'\n  ... and {len(self.problems) - 20} more' if len(self.problems) > 20 else ''
        super().__init__(f'{root}: not a valid LeRobot v2.1 dataset:\n  {shown}{more}')
