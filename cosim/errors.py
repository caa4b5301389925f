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
