"""User-facing errors: bad input is reported, never raised as a traceback."""
from __future__ import annotations


class InputError(Exception):
    """Invalid user input (scenario or batch file, command-line usage).

    `problems` holds one message per problem, each naming the file and the field, e.g.
    ``scenarios/x.yaml: traffic[1].speed: must be >= 0 (got -3)``. The CLI prints them and
    exits with status 2.
    """

    def __init__(self, problems: list[str] | str):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class OutputError(Exception):
    """A command's files could not be written (disk full, quota, read-only or removed
    directory): for `cosim run` not a failure of the run, which is not reported as one. The CLI
    prints the message, which names the directory, the reason and what is kept, and exits with
    status 1 (docs/formats.md "The cosim command")."""


def storage_problem(e: OSError) -> str:
    """What went wrong, for an OutputError's message: the reason and the file, if known."""
    return f"{e.strerror or e}" + (f" ({e.filename})" if e.filename else "")
