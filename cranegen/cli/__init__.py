"""The ``cranegen`` command line.

Exit codes: 0 success, 1 ``build --check`` found differences, 2 bad input
(the message says what, where, and what is allowed), 3 numerical failure
(results up to that moment are kept), 130 interrupted by Ctrl-C and 143
ended by SIGTERM (likewise; 128 + the signal, as a shell reports it), 70 an
internal error (a bug: one line, the traceback with ``CRANEGEN_DEBUG=1``).

An interrupted command ends in one place, :func:`_interrupted`: one line
that says what was kept (each long command states it in ``args.kept``
before its work starts) and the exact command that resumes it.

Every input is checked before any long computation starts: options by
argparse types, the scenario by :func:`cranegen.study.cycle.scenario.validate`,
output folders by creating them and writing a probe file.  So a bad input
costs a second, not a whole run, and never ends in a traceback.
"""

from __future__ import annotations

import os
import shlex
import sys

from ..errors import (INTERNAL_ERROR_EXIT, INTERRUPTED_EXIT, TERMINATED_EXIT, NumericalFailure, Terminated,
                      UserError)
from .fmu_command import cmd_fmu
from .model_commands import cmd_build, cmd_describe, cmd_scenario
from .parser import build_parser
from .run_commands import cmd_compare, cmd_convergence, cmd_report, cmd_simulate
from .study_commands import cmd_calibrate, cmd_model_form, cmd_optimize, cmd_robustness, cmd_sensitivity, cmd_sweep
from .view_commands import cmd_animate, cmd_plot, cmd_view
from .loadchart_command import cmd_loadchart

__all__ = ["main", "build_parser"]


COMMANDS = {"loadchart": cmd_loadchart, "build": cmd_build, "describe": cmd_describe, "simulate": cmd_simulate, "report": cmd_report,
            "scenario": cmd_scenario, "calibrate": cmd_calibrate, "convergence": cmd_convergence,
            "sweep": cmd_sweep, "robustness": cmd_robustness, "model-form": cmd_model_form, "optimize": cmd_optimize, "compare": cmd_compare,
            "animate": cmd_animate, "view": cmd_view, "plot": cmd_plot, "sensitivity": cmd_sensitivity,
            "fmu": cmd_fmu}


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
    """Make SIGTERM (a scheduler's or a container's stop) end a command as Ctrl-C does: results kept, exit 143.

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
        raise Terminated()

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:
        return None


def _interrupted(args, err: KeyboardInterrupt) -> int:
    """The one message of an interrupted command: what ended it, what was kept, the command that resumes.

    ``args.kept`` (text, or a function that returns it once the work has stopped) is set by a long
    command before its work starts; without it, the files written so far are kept.  Returns the exit
    code: :data:`TERMINATED_EXIT` for SIGTERM, else :data:`INTERRUPTED_EXIT`.
    """
    what = "terminated (SIGTERM)" if isinstance(err, Terminated) else "interrupted (Ctrl-C)"
    kept = getattr(args, "kept", None)
    try:
        kept = kept() if callable(kept) else kept
    except Exception:  # noqa: BLE001 - the message must come out whatever went wrong describing it
        kept = None
    parts = [f"cranegen: {what}", kept or "the files written before it are kept"]
    if args is not None and getattr(args, "argv", None) is not None:
        parts.append(f"resume with: {shlex.join(['cranegen', *args.argv])}")
    print("; ".join(parts), file=sys.stderr)
    return TERMINATED_EXIT if isinstance(err, Terminated) else INTERRUPTED_EXIT


def main(argv=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); return the exit code.

    Every failure ends here as one message on stderr and its exit code
    (see the module docstring); a traceback only for an internal error
    with ``CRANEGEN_DEBUG=1``.
    """
    previous = _sigterm_as_interrupt()
    args = None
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
    except KeyboardInterrupt as err:  # Ctrl-C, or SIGTERM (Terminated)
        return _interrupted(args, err)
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
