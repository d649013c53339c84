"""The ``cranegen`` command line.

Exit codes: 0 success, 1 ``build --check`` found differences, 2 bad input
(the message says what, where, and what is allowed), 3 numerical failure
(results up to that moment are kept), 130 interrupted (likewise), 70 an
internal error (a bug: one line, the traceback with ``CRANEGEN_DEBUG=1``).

Every input is checked before any long computation starts: options by
argparse types, the scenario by :func:`cranegen.study.cycle.scenario.validate`,
output folders by creating them and writing a probe file.  So a bad input
costs a second, not a whole run, and never ends in a traceback.
"""

from __future__ import annotations

import os
import sys

from ..errors import INTERNAL_ERROR_EXIT, NumericalFailure, UserError
from .model_commands import cmd_build, cmd_describe, cmd_scenario
from .parser import build_parser
from .run_commands import cmd_compare, cmd_convergence, cmd_report, cmd_simulate
from .study_commands import cmd_calibrate, cmd_optimize, cmd_robustness, cmd_sensitivity, cmd_sweep
from .view_commands import cmd_animate, cmd_plot, cmd_view

__all__ = ["main", "build_parser"]


COMMANDS = {"build": cmd_build, "describe": cmd_describe, "simulate": cmd_simulate, "report": cmd_report,
            "scenario": cmd_scenario, "calibrate": cmd_calibrate, "convergence": cmd_convergence,
            "sweep": cmd_sweep, "robustness": cmd_robustness, "optimize": cmd_optimize, "compare": cmd_compare,
            "animate": cmd_animate, "view": cmd_view, "plot": cmd_plot, "sensitivity": cmd_sensitivity}

def _silence_stdout() -> None:
    """After a broken pipe (``cranegen ... | head``), send the rest of stdout nowhere.

    Otherwise Python's final flush fails again and prints "Exception ignored".
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a file (e.g. captured in tests)
        pass

def _sigterm_as_interrupt():
    """Make SIGTERM (a scheduler's or a container's stop) end a command as Ctrl-C does: results kept, exit 130.

    Only in the process that runs the command: a worker forked from it (a
    process pool) is stopped by SIGTERM as usual.  Returns the previous
    handler (None where signals cannot be set: not the main thread).
    """
    import signal

    owner = os.getpid()

    def handler(signum, frame):
        if os.getpid() != owner:
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            os.kill(os.getpid(), signal.SIGTERM)
            return
        raise KeyboardInterrupt("SIGTERM")

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:
        return None

def main(argv=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit code.

    Every failure ends here as one message on stderr and its exit code
    (see the module docstring); a traceback only for an internal error
    with ``CRANEGEN_DEBUG=1``.
    """
    previous = _sigterm_as_interrupt()
    try:
        args = build_parser().parse_args(argv)
        args.argv = list(sys.argv[1:] if argv is None else argv)  # to tell a user how to resume
        if not args.command:
            raise UserError(f"say which command to run: {', '.join(COMMANDS)} (see `cranegen --help`)")
        return COMMANDS[args.command](args)
    except UserError as err:  # GeneratedCodeMismatch is one too
        print(f"cranegen: error: {err}", file=sys.stderr)
        return UserError.exit_code
    except NumericalFailure as err:
        print(f"cranegen: numerical failure: {err}", file=sys.stderr)
        return NumericalFailure.exit_code
    except KeyboardInterrupt:
        print("cranegen: interrupted (Ctrl-C or SIGTERM); the files written before it are kept; "
              "run the same command again to redo it (a sweep goes on where it stopped)", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _silence_stdout()
        return 0
    except OSError as err:
        # a file or folder the command needed: name it and the reason
        name = f" {err.filename!r}" if err.filename else ""
        print(f"cranegen: error: cannot use{name}: {err.strerror or err}", file=sys.stderr)
        return 2
    except Exception as err:  # noqa: BLE001 - the last line of defence against a traceback
        if os.environ.get("CRANEGEN_DEBUG"):
            raise
        print(f"cranegen: internal error: {type(err).__name__}: {err}\n"
              f"  This is a bug in cranegen, not in your input. Rerun with CRANEGEN_DEBUG=1 for the traceback "
              f"and report it.", file=sys.stderr)
        return INTERNAL_ERROR_EXIT
    finally:
        if previous is not None:  # main() called from a script or a test leaves the handler as it was
            import signal

            signal.signal(signal.SIGTERM, previous)
