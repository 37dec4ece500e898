"""brdfkit: how far local shading is from physically based light transport, and what accuracy costs.

The ``brdfkit`` command.  The command line sits on top of the layers it calls (docs/DESIGN.md,
"Layers"): each subcommand is a module of this package (``brdfkit/cli/render.py`` for ``brdfkit render``,
...) that parses its arguments, calls the stages below and prints; no stage imports it.  Each module
exposes ``configure(parser)`` and ``run(args) -> int``; the benchmarks (brdfkit/bench/) are commands
too and sit beside this package, using its option helpers.  A :class:`UserError`
(bad input) is printed as one line on stderr with exit status 2, no traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import errno
import functools
import importlib
import re
import signal
import sys

from brdfkit.errors import UserError, did_you_mean, quote, shorten_words

#: subcommand → (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "info": ("brdfkit.cli.info", "print the Mitsuba variant, the libLLVM in use and why"),
    "validate": ("brdfkit.cli.validate", "run the BRDF checks (quick form) and print/write the table"),
    "scenes": ("brdfkit.cli.scenes", "list the built-in scenes, or print one as TOML"),
    "plan": ("brdfkit.cli.plan", "which effects a scene calls for at a target error, predicted and decided"),
    "render": ("brdfkit.cli.render", "render a scene with the local renderer or Mitsuba"),
    "compare": ("brdfkit.cli.compare", "compare a test image with a reference: metrics and error maps"),
    "plot": ("brdfkit.cli.plot", "plot BRDF lobes, slices and albedo"),
    "explore": ("brdfkit.cli.explore", "the BRDF plots, interactive in the browser (a local web app)"),
    "report": ("brdfkit.cli.report", "run the default suite and write the accuracy report"),
    "references": ("brdfkit.cli.references", "render or check the built-in suite's committed references"),
    "bench": ("brdfkit.bench", "run a benchmark (candidate and peer timed side by side)"),
    "sweep": ("brdfkit.cli.sweep", "run a sweep over models, parameters and scenes on Dask (resumable)"),
    "lecture": ("brdfkit.cli.lecture", "the lecture's shading artefacts, rendered, measured and drawn"),
    "fit": ("brdfkit.cli.fit", "fit a cheaper stand-in model to a truth material (BRDF or image space)"),
}


# --- options every command spells the same way ------------------------------------------------------

def add_out(parser: argparse.ArgumentParser, help_: str, *, metavar: str = "FILE") -> None:
    """``-o/--out``: where a command writes its main output."""
    parser.add_argument("-o", "--out", default=None, metavar=metavar, help=help_)


def add_json(parser: argparse.ArgumentParser) -> None:
    """``--json``: print the results as JSON on stdout instead of a table."""
    parser.add_argument("--json", action="store_true", help="print the results as JSON on stdout")


def add_progress(parser: argparse.ArgumentParser) -> None:
    """``--progress/--no-progress``: force progress bars on or off (default: on a terminal)."""
    bar = parser.add_mutually_exclusive_group()
    bar.add_argument("--progress", dest="progress", action="store_const", const=True, default=None,
                     help="show progress bars even when stderr is not a terminal")
    bar.add_argument("--no-progress", dest="progress", action="store_const", const=False,
                     help="never show progress bars")


def print_json(data) -> None:
    """``data`` as indented JSON on stdout (inf and NaN written as strings/null, never invalid JSON)."""
    import json
    import math

    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
        if isinstance(x, dict):
            return {str(k): clean(v) for k, v in x.items()}
        if isinstance(x, (list, tuple)):
            return [clean(v) for v in x]
        if hasattr(x, "item") and callable(x.item):  # numpy scalars
            return clean(x.item())
        if hasattr(x, "__fspath__"):
            return str(x)
        return x

    print(json.dumps(clean(data), indent=2, allow_nan=False))


def add_subcommands(parser: argparse.ArgumentParser, commands: dict[str, tuple[str, str]], *, dest: str,
                    required: bool = False) -> None:
    """One subcommand per entry of ``commands`` (name → (module, help)); each module's
    ``configure(parser)`` adds its options and ``run(args)`` is found again as ``args._module``.
    The one dispatcher: ``brdfkit COMMAND`` and ``brdfkit bench NAME`` both use it."""
    sub = parser.add_subparsers(dest=dest, metavar=dest.upper(), required=required)
    for name, (module, help_) in commands.items():
        # argparse %-formats help texts ("1 % bias" would be a format): a literal % is written %%
        p = sub.add_parser(name, help=help_.replace("%", "%%"), description=help_.replace("%", "%%"))
        importlib.import_module(module).configure(p)
        p.set_defaults(_module=module)


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one line on stderr (and exit 2), like every other error; an empty
    value (``-o ''``, ``compare '' B``) is its own error, for every option and argument of every command;
    an unknown choice or option names the nearest known one (:func:`brdfkit.errors.did_you_mean`)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {shorten_words(message)} (see {self.prog} --help)\n")

    def _get_values(self, action, arg_strings):
        # What the line gave (argparse converts string defaults apart, through _get_value); a subcommand's
        # action sees the whole rest of the line, and its own name is checked as a choice.
        if not isinstance(action, argparse._SubParsersAction):
            for arg_string in arg_strings:
                if isinstance(arg_string, str) and not arg_string.strip():
                    raise argparse.ArgumentError(action, f"the value is empty ({quote(arg_string)})")
        return super()._get_values(action, arg_strings)

    def _check_value(self, action, value):
        if action.choices is not None and value not in action.choices:
            choices = ", ".join(map(repr, action.choices))
            raise argparse.ArgumentError(action, f"invalid choice: {quote(value)} (choose from {choices})"
                                                 f"{did_you_mean(value, action.choices)}")

    def parse_args(self, args=None, namespace=None):
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            self.error(f"unrecognized arguments: {' '.join(quote(a)[1:-1] if len(a) > 80 else a for a in extras)}"
                       f"{self._suggest_option(parsed, extras)}")
        return parsed

    def _suggest_option(self, parsed, extras) -> str:
        """"; did you mean '--alpha'?" for the first unknown option, among the options of the (sub)command
        the line chose."""
        parser = self
        while True:  # down to the subcommand chosen (``brdfkit bench renderer`` is two levels)
            sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
            chosen = getattr(parsed, sub.dest, None) if sub is not None else None
            if chosen not in (sub.choices if sub is not None else {}):
                break
            parser = sub.choices[chosen]
        options = [s for a in parser._actions for s in a.option_strings]
        for extra in extras:
            if extra.startswith("-"):
                return did_you_mean(extra.split("=", 1)[0], options)
        return ""


def build_parser() -> argparse.ArgumentParser:
    from brdfkit import __version__

    parser = _Parser(prog="brdfkit", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"brdfkit {__version__}")
    add_subcommands(parser, COMMANDS, dest="command")
    return parser


@functools.lru_cache(maxsize=1)
def _parser() -> argparse.ArgumentParser:
    """:func:`build_parser`, built once per process: parsing leaves a parser as it was, and building one
    (every command's options) is most of an in-process ``main()`` call's time (the tests make thousands)."""
    return build_parser()


def _on_sigterm(signum, frame):
    # A polite kill unwinds like Ctrl-C, so temporary files are removed (brdfkit.io.atomic_write).
    raise KeyboardInterrupt


def _quiet_stdout() -> None:
    """After a broken pipe (``brdfkit compare --json | head``) send the rest of stdout nowhere, so the
    interpreter's final flush does not fail again."""
    import os

    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())


def main(argv: list[str] | None = None) -> int:
    """The ``brdfkit`` command: 0 on success, 1 when a check it ran failed, 2 for a user's mistake
    (one line on stderr, no traceback), 130 when interrupted."""
    command = "brdfkit"
    try:
        signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread (a test calling main() from a worker thread)
        pass
    try:
        parser = _parser()
        try:
            args = parser.parse_args(argv)
        except SystemExit as done:  # --help, --version, or a usage mistake already printed on one line
            return int(done.code or 0)
        if not getattr(args, "command", None):
            parser.print_help()
            return 2
        command = f"brdfkit {args.command}"
        return int(importlib.import_module(args._module).run(args) or 0)
    except UserError as err:
        print(f"{command}: error: {shorten_words(str(err))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        _quiet_stdout()
        return 0
    except OSError as err:
        # Files are written through brdfkit.io (a failure there is a UserError naming the path); what is
        # left is the standard output: ``brdfkit scenes NAME > /dev/full``.
        if err.filename is None and err.errno in _WRITE_ERRNOS:
            _quiet_stdout()
            print(f"{command}: error: cannot write the standard output ({err.strerror or err})", file=sys.stderr)
            return 2
        raise
    except Exception as err:
        # Ctrl-C inside an extension module's import (Mitsuba's set_variant) surfaces as the
        # SystemError or ImportError it caused: still an interruption, not a crash.
        if _caused_by_interrupt(err):
            print(f"{command}: interrupted", file=sys.stderr)
            return 130
        raise


#: The errors of a write that failed for want of room or a device (not a program's mistake).
_WRITE_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG, errno.EROFS)


def _caused_by_interrupt(err: BaseException) -> bool:
    """Whether ``err`` is, or was caused by, a Ctrl-C. Mitsuba turns an exception raised inside a Python
    plugin's constructor during ``load_dict`` into a RuntimeError carrying only the text of its traceback,
    whose last line then names the KeyboardInterrupt."""
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, KeyboardInterrupt):
            return True
        if isinstance(err, RuntimeError) and re.search(r"^KeyboardInterrupt\b", str(err), re.MULTILINE):
            return True
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return False

