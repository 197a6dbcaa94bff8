"""The one error type for bad user input.

Every problem a user can fix (a malformed file, a missing key, a folder that is
not a motion library) is raised as :class:`InputError`, which names the file and
the problem in one line. The CLIs turn it into that line on stderr and exit
code 2; library callers can catch it.
"""

from __future__ import annotations

from pathlib import Path


class InputError(ValueError):
    """Bad input: ``str(err)`` is ``"<path>: <problem>"`` on one line."""

    def __init__(self, path: str | Path | None, problem: str):
        self.path = None if path is None else Path(path)
        self.problem = " ".join(str(problem).split())  # always one line
        super().__init__(self.problem if path is None else f"{path}: {self.problem}")

    def __reduce__(self):  # picklable, so worker processes can report it
        return (type(self), (self.path, self.problem))
