"""The optional MONA backend: ltlf2dfa writes the MONA program, MONA builds the automaton,
and its transition table is read back over our alphabet."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from prefc.base.choices import LtlfBackend
from prefc.logic.alphabet import Letter
from prefc.logic.dfa import DFA, fresh_initial, minimize
from prefc.logic.ltlf import Formula
from prefc.logic.progression import ltlf_to_dfa

if TYPE_CHECKING:  # the symbolic alphabet (and `dd`) is imported only when used
    from prefc.logic.guards import Guard, GuardSpace
    from prefc.logic.symbolic import SymbolicDFA


class BackendError(RuntimeError):
    """The external LTLf backend (ltlf2dfa + MONA) is absent or failed (E0402)."""



MONA_LOCK = threading.Lock()  # ltlf2dfa keeps global state (parser, a fixed automa.mona file)
_PARSER = None
_STATE_LINE = re.compile(r"^State (\d+): ([01X]*) -> state (\d+)\s*$")


def mona_available() -> bool:
    """Whether ltlf2dfa is importable and the ``mona`` binary is on PATH."""
    try:
        import ltlf2dfa  # noqa: F401
    except ImportError:
        return False
    return shutil.which("mona") is not None


def _mona_program(f: Formula, names: dict[str, str]) -> str:
    global _PARSER
    try:
        from ltlf2dfa.base import MonaProgram
        from ltlf2dfa.parser.ltlf import LTLfParser
    except ImportError as err:  # pragma: no cover - depends on the install
        raise BackendError("ltlf2dfa is not installed (pip install 'prefc[mona]')") from err
    text = f.substitute({a: Formula("atom", (), n) for a, n in names.items()}).to_string()
    with MONA_LOCK:
        if _PARSER is None:
            _PARSER = LTLfParser()
        parsed = _PARSER(text)
        return MonaProgram(parsed).mona_program()


def _run_mona(program: str, timeout: float) -> str:
    exe = shutil.which("mona")
    if exe is None:
        raise BackendError("the `mona` binary is not on PATH")
    fd, path = tempfile.mkstemp(suffix=".mona", prefix="prefc-")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(program)
        try:
            done = subprocess.run(
                [exe, "-q", "-u", "-w", path], capture_output=True, text=True,
                timeout=timeout, check=False,
            )
        except subprocess.TimeoutExpired as err:
            raise BackendError(f"MONA timed out after {timeout} s") from err
    finally:
        os.unlink(path)
    if done.returncode < 0:  # killed by a signal: its printout of the automaton is cut off
        raise BackendError(f"MONA crashed ({_signal_name(-done.returncode)})"
                           f"{_size_note(done.stdout)}")
    if "Transitions:" not in done.stdout:
        raise BackendError(f"MONA failed: {(done.stderr or done.stdout).strip()[:500]}")
    return done.stdout


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


def _size_note(output: str) -> str:
    got = re.search(r"Automaton has (\d+) states? and (\d+) BDD-node", output)
    if not got:
        return ""
    return f" while printing its automaton of {got.group(1)} states, {got.group(2)} BDD nodes"


def _mona_table(output: str, names: dict[str, str]
                ) -> tuple[list[str], int, np.ndarray, list[tuple[int, str, int]]]:
    """MONA's automaton: (the atom of each free variable, the initial state, acceptance,
    the transitions (source, variable bits with X for either, target))."""
    header = re.search(r"free variables:[ \t]*(.*)$", output, re.MULTILINE)
    by_var = {n.upper(): a for a, n in names.items()}
    variables = [by_var[v] for v in (header.group(1).split() if header else [])]
    init_m = re.search(r"Initial state:\s*(\d+)", output)
    acc_m = re.search(r"Accepting states:[ \t]*(.*)$", output, re.MULTILINE)
    n_m = re.search(r"Automaton has (\d+) state", output)
    if not (init_m and acc_m and n_m):
        raise BackendError("unexpected MONA output")
    accepting = np.zeros(int(n_m.group(1)), dtype=bool)
    accepting[[int(x) for x in acc_m.group(1).split()]] = True
    moves = [(int(m.group(1)), m.group(2), int(m.group(3)))
             for m in map(_STATE_LINE.match, output.splitlines()) if m]
    return variables, int(init_m.group(1)), accepting, moves


def _parse_mona(output: str, names: dict[str, str], alphabet: tuple[Letter, ...]) -> DFA:
    variables, mona_init, accepting, moves = _mona_table(output, names)
    n = accepting.size
    # letter bits per free variable
    bits = np.array(
        [[v in letter for v in variables] for letter in alphabet], dtype=bool
    ).reshape(len(alphabet), len(variables))
    delta = np.full((n, len(alphabet)), -1, dtype=np.int64)
    for src, guard, dst in moves:
        match = np.ones(len(alphabet), dtype=bool)
        for j, ch in enumerate(guard):
            if ch == "1":
                match &= bits[:, j]
            elif ch == "0":
                match &= ~bits[:, j]
        delta[src, match & (delta[src] < 0)] = dst
    if (delta < 0).any():
        raise BackendError("MONA transition table is incomplete")
    # MONA's state 0 reads a dummy first position; the empty trace is the state it leads to
    first = int(delta[mona_init, 0]) if len(alphabet) else mona_init
    raw, acc, init = fresh_initial(delta, accepting, first)
    acc[init] = False
    return minimize(DFA(alphabet, raw, acc, init))


def mona_dfa(f: Formula, alphabet: Sequence[Letter], timeout: float = 60.0) -> DFA:
    """The DFA of ``f`` on non-empty words, built by ltlf2dfa + MONA."""
    alphabet = tuple(frozenset(x) for x in alphabet)
    names = {a: f"v{i}" for i, a in enumerate(sorted(f.atoms))}
    program = _mona_program(f, names)
    output = _run_mona(program, timeout)
    return _parse_mona(output, names, alphabet)


def _parse_mona_symbolic(output: str, names: dict[str, str], atoms: tuple[str, ...],
                         space: GuardSpace) -> SymbolicDFA:
    from prefc.logic.symbolic import minimize_symbolic

    variables, mona_init, accepting, moves = _mona_table(output, names)
    n = accepting.size
    lits = [space.var(a) for a in variables]
    rows: list[dict[int, Guard]] = [{} for _ in range(n)]
    for src, bits, dst in moves:
        g = space.true
        for lit, ch in zip(lits, bits, strict=False):
            if ch == "1":
                g = g & lit
            elif ch == "0":
                g = g & ~lit
        row = rows[src]
        row[dst] = row[dst] | g if dst in row else g
    edges = [tuple(r.items()) for r in rows]
    first = edges[mona_init][0][0]  # the dummy first position, read by any letter
    edges.append(edges[first])  # a fresh initial state for the empty trace
    out = np.concatenate([accepting, [False]])
    return minimize_symbolic(atoms, edges, out.tolist(), n, space)


def mona_output(f: Formula, timeout: float = 60.0) -> tuple[dict[str, str], str]:
    """ltlf2dfa's MONA program for ``f`` run by MONA: (atom → MONA variable, MONA's text)."""
    names = {a: f"v{i}" for i, a in enumerate(sorted(f.atoms))}
    return names, _run_mona(_mona_program(f, names), timeout)


def read_mona_symbolic(f: Formula, names: dict[str, str], output: str,
                       atoms: Sequence[str] | None = None,
                       space: GuardSpace | None = None) -> SymbolicDFA:
    """MONA's automaton for ``f`` (from ``mona_output``) as a minimal symbolic DFA."""
    from prefc.logic.guards import SPACE

    space = space or SPACE
    all_atoms = tuple(sorted(set(atoms or ()) | set(f.atoms)))
    return _parse_mona_symbolic(output, names, all_atoms, space)


def mona_symbolic(f: Formula, atoms: Sequence[str] | None = None, timeout: float = 60.0,
                  space: GuardSpace | None = None) -> SymbolicDFA:
    """The symbolic DFA of ``f`` on non-empty words, built by ltlf2dfa + MONA (its BDD
    transitions read back as guards; no letter is enumerated)."""
    names, output = mona_output(f, timeout)
    return read_mona_symbolic(f, names, output, atoms, space)


def ltlf_to_dfa_backend(f: Formula, alphabet: Sequence[Letter],
                        backend: str = LtlfBackend.NATIVE) -> DFA:
    """Dispatch to the native translation or to MONA."""
    if backend == LtlfBackend.NATIVE:
        return ltlf_to_dfa(f, alphabet)
    if backend == LtlfBackend.MONA:
        return mona_dfa(f, alphabet)
    raise ValueError(f"unknown LTLf backend {backend!r} (native | mona)")


def symbolic_backend(f: Formula, atoms: Sequence[str], backend: str = "native") -> SymbolicDFA:
    """The symbolic DFA of ``f`` over the powerset of ``atoms``, natively or by MONA."""
    if backend == "native":
        from prefc.logic.symbolic_progression import ltlf_to_symbolic

        return ltlf_to_symbolic(f, atoms)
    if backend == "mona":
        return mona_symbolic(f, atoms)
    raise ValueError(f"unknown LTLf backend {backend!r} (native | mona)")
