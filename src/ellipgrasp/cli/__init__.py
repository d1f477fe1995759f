"""Command line: ``ellipgrasp evaluate FILE``, ``demo``, ``reproduce``, ``accuracy``, ``plan MESH``,
``show MESH``, ``bench``, ``dataset SOURCES --out DIR``, ``warmup``.

Only argument parsing and printing live here; everything is reachable from Python.

Exit codes: 0 done; 2 bad input (arguments, files, meshes) or an output file that cannot be written,
with one line ``ellipgrasp: error: ...`` on stderr; 1 when stdout is closed before all output is
written (``ellipgrasp evaluate f.json | head -1``: the rest is dropped quietly, as the Python docs
recommend for SIGPIPE); 3 when ``dataset`` wrote its data set but some objects failed (listed in
its manifest; rerunning retries them); 130 on Ctrl-C. Any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections.abc import Sequence

from ellipgrasp.cli.parser import MAX_FINGERS, MAX_SIDES, ParserExit, UsageError, build_parser, one_line

__all__ = ["MAX_FINGERS", "MAX_SIDES", "build_parser", "main"]


def _error(message: str) -> None:
    """Print ``ellipgrasp: error: MESSAGE`` as one line on stderr."""
    print(one_line(f"ellipgrasp: error: {message}"), file=sys.stderr)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings as one line each: ``ellipgrasp: warning: ...``."""
    print(one_line(f"ellipgrasp: warning: {message}"), file=sys.stderr)


def _drop_stdout() -> None:
    """Point stdout at devnull so that the flush at exit does not fail again (the Python docs' note
    on SIGPIPE); a stdout without a file descriptor (captured in-process) is left as it is."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass


def _run(argv: Sequence[str] | None) -> int:
    """Parse and run one command; stdout is flushed here, so that a closed pipe raises here."""
    try:
        args = build_parser().parse_args(argv)
    except ParserExit as done:
        code = done.status
    else:
        code = args.run(args)
    sys.stdout.flush()
    return code


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line on ``argv`` (default ``sys.argv[1:]``); returns the exit code.

    Bad input (an argument argparse refuses, ValueError, TypeError, an OSError such as an unreadable
    or unwritable path, MemoryError) prints one line ``ellipgrasp: error: ...`` on stderr and
    returns 2; stdout closed early (BrokenPipeError) returns 1 quietly; Ctrl-C returns 130.
    Warnings print as one line each. Any other exception is a bug and propagates with its traceback.
    """
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        try:
            return _run(argv)
        except BrokenPipeError:
            _drop_stdout()
            return 1
        except UsageError as error:
            _error(str(error))
        except (ValueError, TypeError) as error:
            _error(str(error) or type(error).__name__)
        except MemoryError as error:
            _error(f"out of memory{f' ({error})' if str(error) else ''}: the input is too large.")
        except OSError as error:
            _error(f"{error.strerror or error}{f' ({error.filename!r})' if error.filename else ''}.")
        except KeyboardInterrupt:
            print("ellipgrasp: interrupted.", file=sys.stderr)
            return 130
    return 2
