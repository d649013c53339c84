"""The two kinds of failure a user can meet, and their exit codes.

* :class:`UserError` — bad input (a scenario value, an option, a file): the
  message says what was wrong, where, and what is allowed.  Exit code 2.
* :class:`NumericalFailure` — the numbers went wrong (statics did not
  converge, the state diverged): the message names the time and the
  offending quantity; results up to that moment are kept.  Exit code 3.
"""

from __future__ import annotations


class UserError(Exception):
    exit_code = 2


class NumericalFailure(Exception):
    exit_code = 3

    def __init__(self, message: str, partial_output=None):
        super().__init__(message)
        self.partial_output = partial_output
