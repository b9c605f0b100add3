"""Reading a spec from disk: the main file, its imports (files and `std/...`), `.prefltlf`.

Imports are resolved depth first; every file is parsed once. The result is the flat list of
items in import order, each still pointing at its own file through its spans.
"""

from __future__ import annotations

from pathlib import Path

from prefc import ast
from prefc.diagnostics import Diagnostic, PrefcError, Reporter
from prefc.resources import stdlib_dir
from prefc.source import SourceFile, Span
from prefc.syntax import parse

STDLIB_PREFIX = "std/"


def read_source(path: str | Path, *, origin: Span | None = None) -> SourceFile:
    """Read a file as UTF-8, turning I/O problems into located diagnostics."""
    try:
        return SourceFile.from_path(path)
    except UnicodeDecodeError as exc:
        raise PrefcError([Diagnostic.error(
            "E0002", f"{path} is not valid UTF-8 (byte {exc.start})", origin,
            help="save the file as UTF-8")]) from None
    except OSError as exc:
        raise PrefcError([Diagnostic.error(
            "E0001", f"cannot read {path}: {exc.strerror or exc}", origin)]) from None


def _stdlib_source(name: str, origin: Span) -> SourceFile:
    rel = name[len(STDLIB_PREFIX):]
    resource = stdlib_dir().joinpath(*rel.split("/"))
    if ".." in rel.split("/") or not resource.is_file():
        available = sorted(p.name for p in stdlib_dir().iterdir() if p.name.endswith(".pref"))
        raise PrefcError([Diagnostic.error(
            "E0205", f"no standard library module `{name}`", origin,
            help="available: " + ", ".join(f"std/{a}" for a in available))])
    return SourceFile(f"<stdlib>/{rel}", resource.read_text(encoding="utf-8"))


def load_items(source: SourceFile) -> list[ast.Item]:
    """Parse a file and everything it imports; imports come before the importing file."""
    if source.path.endswith(".prefltlf"):
        from prefc.prefltlf import parse_prefltlf

        return parse_prefltlf(source)
    reporter = Reporter()
    items: list[ast.Item] = []
    done: set[str] = set()

    def visit(src: SourceFile, stack: tuple[str, ...]) -> None:
        key = _key(src.path)
        done.add(key)
        spec = parse(src)
        for item in spec.items:
            if not isinstance(item, ast.Import):
                continue
            try:
                dep = _resolve(item, src)
            except PrefcError as exc:
                reporter.diagnostics.extend(exc.diagnostics)
                continue
            dep_key = _key(dep.path)
            if dep_key in stack or dep_key == key:
                reporter.error("E0206", f"import cycle: `{item.path}` imports this file again",
                               item.path_span)
                continue
            if dep_key not in done:
                try:
                    visit(dep, (*stack, key))
                except PrefcError as exc:
                    reporter.diagnostics.extend(exc.diagnostics)
        items.extend(i for i in spec.items if not isinstance(i, ast.Import))

    visit(source, ())
    reporter.raise_if_errors()
    return items


def _key(path: str) -> str:
    if path.startswith("<stdlib>"):
        return path
    return str(Path(path).resolve())


def _resolve(item: ast.Import, importer: SourceFile) -> SourceFile:
    if item.path.startswith(STDLIB_PREFIX):
        return _stdlib_source(item.path, item.path_span)
    base = Path(".") if importer.path.startswith("<stdlib>") else Path(importer.path).parent
    target = base / item.path
    if not target.is_file():
        raise PrefcError([Diagnostic.error(
            "E0205", f"cannot find `{item.path}` (looked for {target})", item.path_span,
            help="paths are relative to the importing file; `std/...` is the standard "
                 "library")])
    return read_source(target, origin=item.path_span)
