"""The two kinds of failure a user can meet, and their exit codes.

* :class:`UserError` — bad input (a scenario value, an option, a file): the
  message says what was wrong, where, and what is allowed.  Exit code 2.
* :class:`NumericalFailure` — the numbers went wrong (statics did not
  converge, the state diverged): the message names the time and the
  offending quantity; results up to that moment are kept.  Exit code 3.

Both are raised with a complete, user-facing message: the command line
prints it as one line, without a traceback (:func:`cranegen.cli.main`).
Anything else that escapes is a bug (exit code 70).
"""

from __future__ import annotations


class UserError(Exception):
    """Bad input; the message names the location (file and key, or option) and what is allowed."""

    exit_code = 2


class GeneratedCodeMismatch(UserError):
    """The files of a generated unit do not belong together (a C file edited or from another build).

    A user's situation, not a bug: the message says to run ``cranegen build``.
    """


class NumericalFailure(Exception):
    """The computation failed numerically; the message names the time and the quantity.

    Parameters
    ----------
    message : what failed, when (s) and in which quantity
    partial_output : folder holding the results up to the failure, if any were written
    """

    exit_code = 3

    def __init__(self, message: str, partial_output=None):
        super().__init__(message)
        self.partial_output = partial_output


#: exit code of an internal error (a bug in cranegen), as EX_SOFTWARE in sysexits.h
INTERNAL_ERROR_EXIT = 70
#: exit codes of a command ended by Ctrl-C (SIGINT) and by SIGTERM: 128 + the signal, as a shell reports them
INTERRUPTED_EXIT = 130
TERMINATED_EXIT = 143


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived (a batch system's time limit, ``scancel``, ``kill``): handled as Ctrl-C is.

    A KeyboardInterrupt, so every ``except KeyboardInterrupt`` that keeps partial results keeps them for
    SIGTERM too; the command line tells the two apart only in its message and exit code.
    """


def did_you_mean(name, allowed, cutoff: float = 0.6) -> str:
    """``"; did you mean 'x'?"`` for the closest of ``allowed`` to ``name`` (difflib), or ``""``.

    The one suggestion every "unknown ..." message of cranegen appends; ``cutoff`` is difflib's
    (0..1, higher asks for a closer match).
    """
    import difflib

    close = difflib.get_close_matches(str(name), [str(a) for a in allowed], n=1, cutoff=cutoff)
    return f"; did you mean {close[0]!r}?" if close else ""
