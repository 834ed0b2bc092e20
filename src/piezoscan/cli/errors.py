"""How a command ends on the terminal: one error line, warnings held back, a closed pipe quiet.

:func:`piezoscan.cli.main` runs each command under :func:`held_warnings` and turns what it
raises into one line with :func:`error_line`; :func:`closed_pipe` ends quietly when the reader
of the output went away (``piezoscan scan | head``); :func:`one_line_usage_errors` makes a bad
command line one line too.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import os
import sys
import warnings
from collections.abc import Iterator
from typing import NoReturn


def error_line(command: str, exc: BaseException | str) -> int:
    """Print the one-line error of ``command`` on stderr; return exit status 2."""
    lines = [part.strip() for part in str(exc).splitlines() if part.strip()]
    print(f"{command}: error: {' '.join(lines)}", file=sys.stderr)
    return 2


def closed_pipe() -> int:
    """End quietly after the output pipe closed; return exit status 141 (128 + SIGPIPE).

    Standard output is pointed at the null device, so Python's final flush raises no second
    error.
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass
    return 141


def flush_stdout() -> str | None:
    """Flush standard output: None when it went out, "pipe" when the pipe is closed, or the
    reason the output could not be written (a full disk, say)."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        return "pipe"
    except OSError as exc:
        return f"cannot write the output: {exc.strerror or exc}"
    except (ValueError, AttributeError):  # stdout closed or replaced by the caller
        pass
    return None


@contextlib.contextmanager
def held_warnings() -> Iterator[list]:
    """Record every warning raised inside; the caller shows them (:func:`show_warnings`) only
    when the command succeeds, so an error is one line with nothing before it."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        yield caught


def show_warnings(command: str, caught: list) -> None:
    """Show held warnings: numerical ones (``RuntimeWarning``) once each as one line, others
    as Python shows them."""
    seen = set()
    for w in caught:
        if issubclass(w.category, RuntimeWarning):
            text = f"{command}: warning: {' '.join(str(w.message).split())}"
            if text not in seen:
                seen.add(text)
                print(text, file=sys.stderr)
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def one_line_usage_errors(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Make ``parser`` and its sub-command parsers report a bad command line in one line.

    argparse prints the whole usage before its error; here the error is one line naming the
    command and where the options are listed, exit status 2 as before.
    """
    def error(p: argparse.ArgumentParser, message: str) -> NoReturn:
        p.exit(2, f"{p.prog}: error: {' '.join(message.split())} (see {p.prog} --help)\n")

    parser.error = functools.partial(error, parser)  # type: ignore[method-assign]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                one_line_usage_errors(sub)
    return parser
