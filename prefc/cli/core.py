"""The `prefc` command line: parse flags, call :mod:`prefc.api`, render.

Exit codes come from the catalogue: 0 ok, 1 errors in the spec, 2 usage or I/O problems,
3 backend or solver failure.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import os
import signal
import sys
import typing
from collections.abc import Callable, Iterator, Sequence
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console

from prefc.base import files, progress
from prefc.base.catalogue import CATALOGUE, exit_class
from prefc.base.choices import (
    DEFAULT_LTLF_BACKEND,
    DEFAULT_MAX_PDFA_STATES,
    DEFAULT_MAX_PRODUCT_STATES,
    DEFAULT_MAX_STATES,
    AlphabetKind,
    Completion,
    LtlfBackend,
    Ordering,
    Semantics,
)
from prefc.base.diagnostics import Diagnostic, PrefcError, render_all
from prefc.base.examples import EXAMPLE_FILES, EXAMPLES, SOLVED
from prefc.base.source import SourceFile
from prefc.compiler import Compiled, Options, compile_file, compile_source
from prefc.lang.loader import read_source
from prefc.spec.names import parse_overrides

INTERRUPTED = 130  # the exit status of a run ended by Ctrl-C

app = typer.Typer(add_completion=True, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="prefc: preference-based planning over LTLf goals in stochastic "
                       "environments.")


def _version(value: bool) -> None:
    if value:
        from prefc.base.version import __version__

        typer.echo(f"prefc {__version__}")
        raise typer.Exit(0)


@app.callback()
def _main(version: Annotated[bool, typer.Option("--version", callback=_version,
                                                is_eager=True, help="print the version")]
          = False) -> None:
    """prefc: preference-based planning over LTLf goals in stochastic environments."""


class Format(StrEnum):
    human = "human"
    short = "short"
    json = "json"


SpecPath = Annotated[Path, typer.Argument(help="the .pref (or .prefltlf) file")]
OrderOpt = Annotated[Ordering, typer.Option("--order", help="the stochastic ordering")]
FormatOpt = Annotated[Format, typer.Option("--format", help="output: human | short | json")]

# The compile options every command that compiles a spec takes, declared once.
COMPILE_OPTIONS: list[inspect.Parameter] = [
    inspect.Parameter("define", inspect.Parameter.KEYWORD_ONLY, default=None, annotation=Annotated[
        list[str] | None, typer.Option("-D", "--define", metavar="NAME=VALUE",
                                       help="override a constant")]),
    inspect.Parameter("semantics", inspect.Parameter.KEYWORD_ONLY, default=None,
                      annotation=Annotated[Semantics | None, typer.Option(
                          help="comparison semantics (default: the spec's, else MaxAE)")]),
    inspect.Parameter("completion", inspect.Parameter.KEYWORD_ONLY, default=None,
                      annotation=Annotated[Completion | None, typer.Option(
                          help="where the completion goal ranks (default: the spec's, else "
                               "worst)")]),
    inspect.Parameter("alphabet", inspect.Parameter.KEYWORD_ONLY, default=None,
                      annotation=Annotated[AlphabetKind | None, typer.Option(
                          "--alphabet", help="the letters (overrides the spec)")]),
    inspect.Parameter("ltlf_backend", inspect.Parameter.KEYWORD_ONLY,
                      default=LtlfBackend(DEFAULT_LTLF_BACKEND), annotation=Annotated[
                          LtlfBackend, typer.Option("--ltlf-backend", help="LTLf → DFA")]),
    inspect.Parameter("max_states", inspect.Parameter.KEYWORD_ONLY, default=DEFAULT_MAX_STATES,
                      annotation=Annotated[int, typer.Option(
                          help="stop the MDP build beyond this many states")]),
    inspect.Parameter("quiet", inspect.Parameter.KEYWORD_ONLY, default=False,
                      annotation=Annotated[bool, typer.Option(
                          "--quiet", "-q", help="no progress display on stderr")]),
    inspect.Parameter("max_product_states", inspect.Parameter.KEYWORD_ONLY,
                      default=DEFAULT_MAX_PRODUCT_STATES, annotation=Annotated[int, typer.Option(
                          help="stop the product build beyond this many states")]),
    inspect.Parameter("max_pdfa_states", inspect.Parameter.KEYWORD_ONLY,
                      default=DEFAULT_MAX_PDFA_STATES, annotation=Annotated[int, typer.Option(
                          help="stop the PDFA build beyond this many states")]),
]


def compile_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """Give a command the shared compile flags; it receives them as ``options: Options``."""
    signature = inspect.signature(command)
    hints = typing.get_type_hints(command, include_extras=True)  # the annotations, evaluated
    own = [p.replace(annotation=hints.get(name, p.annotation))
           for name, p in signature.parameters.items() if name != "options"]
    names = [p.name for p in COMPILE_OPTIONS if p.name != "quiet"]

    @functools.wraps(command)
    def wrapper(**kwargs: Any) -> Any:
        shared = {name: kwargs.pop(name) for name in names}
        quiet = kwargs.pop("quiet") or kwargs.get("fmt") == Format.json
        options = make_options(**shared)
        with np.errstate(divide="raise", over="raise", invalid="raise", under="ignore"), \
                progress_display(quiet):
            try:
                return command(options=options, **kwargs)
            except FloatingPointError as exc:  # numpy warnings never reach the user
                raise fail(Output(Format.human), [Diagnostic.error(
                    "E0606", f"numerical failure: {exc}",
                    help="this is a bug in prefc; please report it with the spec")]) from None
            except KeyboardInterrupt:  # main's signal handler has said so
                raise typer.Exit(INTERRUPTED) from None

    wrapper.__signature__ = signature.replace(  # type: ignore[attr-defined]
        parameters=[p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own]
        + COMPILE_OPTIONS)
    return wrapper


@contextlib.contextmanager
def progress_display(quiet: bool) -> Iterator[None]:
    """A status line on stderr with each long step's progress, when stderr is a terminal."""
    console = Console(stderr=True)
    if quiet or not console.is_terminal:
        yield
        return
    with console.status("") as status:
        def show(stage: str, fields: dict[str, object]) -> None:
            parts = ", ".join(f"{k.replace('_', ' ')} {v:,}" if isinstance(v, int)
                              else f"{k} {v}" for k, v in fields.items())
            status.update(f"{stage}: {parts}")

        with progress.listening(show):
            yield


def make_options(define: list[str] | None, semantics: Semantics | None,
                 completion: Completion | None, alphabet: AlphabetKind | None,
                 ltlf_backend: LtlfBackend, max_states: int, max_product_states: int,
                 max_pdfa_states: int) -> Options:
    """The compile options of the flags; a malformed -D is reported at once (E0212)."""
    try:
        overrides = parse_overrides(define or [])
    except PrefcError as exc:
        raise fail(Output(Format.human), exc.diagnostics) from None
    return Options(semantics and str(semantics), completion and str(completion),
                   alphabet and str(alphabet), str(ltlf_backend), overrides, max_states,
                   max_product_states, max_pdfa_states)


def usage_error(message: str) -> typer.Exit:
    """Print a usage error; the caller raises the returned Exit (exit 2)."""
    typer.echo(f"prefc: error: {message}", err=True)
    return typer.Exit(2)


def exit_code(diagnostics: list[Diagnostic]) -> int:
    return int(exit_class(diagnostics))


class Output:
    """Where diagnostics go: stderr, as text or as one JSON document."""

    def __init__(self, fmt: Format):
        self.fmt = fmt

    def report(self, diagnostics: list[Diagnostic]) -> None:
        if diagnostics:
            typer.echo(render_all(diagnostics, self.fmt.value), err=True)


def fail(out: Output, diagnostics: list[Diagnostic]) -> typer.Exit:
    """Report the diagnostics; the caller raises the returned Exit."""
    out.report(diagnostics)
    return typer.Exit(exit_code(diagnostics))


def run_compile(path: Path, options: Options, out: Output, *, with_mdp: bool = True
                ) -> Compiled:
    """Compile or exit with the diagnostics' exit code."""
    try:
        compiled = compile_file(path, options, with_mdp=with_mdp)
    except PrefcError as exc:
        raise fail(out, exc.diagnostics) from None
    out.report(compiled.diagnostics)
    return compiled


def write_output(text: str, output: Path | None) -> None:
    """``text`` to stdout, or atomically to the file ``output`` (its folder is created)."""
    text = text if text.endswith("\n") else text + "\n"
    if output is None:
        sys.stdout.write(text)
        return
    try:
        output.parent.mkdir(parents=True, exist_ok=True)
        files.write_text(output, text)
    except OSError as exc:
        raise usage_error(f"cannot write {output}: {exc.strerror or exc}") from None


def check_writable(path: Path, flag: str, *, inputs: Sequence[Path] = (),
                   suffixes: Sequence[str] = ()) -> None:
    """Before any work: the output ``path`` of ``flag`` can be written, is not a folder, and
    is none of the ``inputs``; a usage error (exit 2) otherwise."""
    if suffixes and path.suffix.lower() not in suffixes:
        raise usage_error(f"{flag} {path}: use one of {', '.join(suffixes)}")
    if path.is_dir():
        raise usage_error(f"{flag} {path}: is a folder, not a file")
    for source in inputs:
        if files.same_file(path, source):
            raise usage_error(f"{flag} {path}: would overwrite the input {source}")
    parent = path.parent if str(path.parent) else Path(".")
    existing = next((p for p in (parent, *parent.parents) if p.exists()), Path("."))
    if not existing.is_dir() or not os.access(existing, os.W_OK):
        raise usage_error(f"{flag} {path}: cannot write in {existing}")


class Color(StrEnum):
    auto = "auto"
    always = "always"
    never = "never"


def use_color(color: Color) -> bool:
    """Colour for stderr: `always`, `never`, or (auto) a terminal without NO_COLOR set."""
    if color == Color.auto:
        return sys.stderr.isatty() and not os.environ.get("NO_COLOR")
    return color == Color.always


@app.command("check")
@compile_options
def check_cmd(specs: Annotated[list[Path], typer.Argument(
                  help="the .pref (or .prefltlf) files; `-` reads stdin")],
              fmt: FormatOpt = Format.human,
              color: Annotated[Color, typer.Option(
                  help="colour the diagnostics: auto (a terminal, unless NO_COLOR) | always | "
                       "never")] = Color.auto, *, options: Options) -> None:
    """Check specs and report diagnostics (editor friendly with --format short|json)."""
    everything: list[Diagnostic] = []
    code = 0
    for spec in specs:
        try:
            source = (SourceFile("<stdin>", sys.stdin.read()) if str(spec) == "-"
                      else read_source(spec))
            diagnostics = compile_source(source, options).diagnostics
        except PrefcError as exc:
            diagnostics = exc.diagnostics
        everything += diagnostics
        if fmt != Format.json and diagnostics:
            painted = use_color(color)
            typer.echo(render_all(diagnostics, fmt.value, color=painted), err=True,
                       color=painted or None)
        code = max(code, exit_code(diagnostics))
        if exit_code(diagnostics) == 0 and fmt == Format.human:
            warnings = sum(d.severity == "warning" for d in diagnostics)
            typer.echo(f"{spec}: ok" + (f" ({warnings} warning{'s' * (warnings != 1)})"
                                        if warnings else ""), err=True)
    if fmt == Format.json:
        typer.echo(render_all(everything, "json"))
    raise typer.Exit(code)


def example_diagnostics(key: str) -> list[Diagnostic]:
    """What prefc says on the `explain` example of ``key``: compiled (then solved for the
    codes of ``SOLVED``), read as ``EXAMPLE_FILES[key]`` or `example.pref`."""
    source = SourceFile(EXAMPLE_FILES.get(key, "example.pref"), EXAMPLES[key])
    try:
        compiled = compile_source(source)
        if key in SOLVED:
            from prefc import api

            api.make_momdp(compiled)
        return list(compiled.diagnostics)
    except PrefcError as exc:
        return list(exc.diagnostics)


@app.command("explain")
def explain_cmd(code: Annotated[str, typer.Argument(help="a diagnostic code, e.g. E0301")]
                ) -> None:
    """Explain a diagnostic code."""
    key = code.upper()
    if key not in CATALOGUE:
        raise usage_error(f"unknown code `{code}`; codes: {', '.join(sorted(CATALOGUE))}")
    entry = CATALOGUE[key]
    typer.echo(f"{key}: {entry.title}\n\n{entry.text}")
    example = EXAMPLES.get(key)
    if example is not None:
        shown = [d for d in example_diagnostics(key) if d.code == key]
        typer.echo("\nExample:\n\n" + "".join(f"    {ln}\n" for ln in example.splitlines())
                   + "\nprefc says:\n\n" + render_all(shown))


def interrupted(_signum: int, _frame: object) -> None:
    """Ctrl-C: one line, then unwind (temporary output files are removed on the way)."""
    sys.stderr.write("prefc: interrupted\n")
    sys.stderr.flush()
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # a second Ctrl-C ends at once
    raise KeyboardInterrupt


def leave_interrupted() -> None:
    """End an interrupted run with exit 130 and no interpreter finalisation: the unwinding
    has removed the temporary outputs, and what an interrupted stage leaves behind (a
    worker thread inside a C call) must not crash the shutdown."""
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    os._exit(INTERRUPTED)


def main() -> None:
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10_000))
    signal.signal(signal.SIGINT, interrupted)
    try:
        app()
    except SystemExit as exc:
        # the work is done and its outputs are written: a Ctrl-C while the interpreter
        # shuts down (Python then restores the default handler) changes nothing
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if exc.code == INTERRUPTED:
            leave_interrupted()
        raise
    except KeyboardInterrupt:
        leave_interrupted()
    except Exception as exc:  # an internal error is a bug, but never a raw traceback
        if os.environ.get("PREFC_DEBUG"):
            raise
        typer.echo(f"prefc: internal error: {type(exc).__name__}: {exc}\n"
                   "  (this is a bug in prefc; rerun with PREFC_DEBUG=1 for the traceback)",
                   err=True)
        sys.exit(3)
