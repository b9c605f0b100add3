"""A MONA run that dies by a signal is a backend error, not a cut-off automaton."""

from __future__ import annotations

import pytest

pytest.importorskip("ltlf2dfa", reason="the MONA backend needs ltlf2dfa (pip install prefc[mona])")

from prefc.logic.families import read_formula
from prefc.logic.mona import BackendError, mona_output

# what MONA printed of case_08_50_05 (whitemech/finite-synthesis-datasets) before SIGSEGV
CUT_OFF = """\
DFA for formula with free variables: V0 V1
Initial state: 0
Accepting states: 2
Rejecting states: 0 1

Automaton has 3 states and 5 BDD-nodes
Transitions:
State 0: XX -> state 1
State 1: 0X -> st"""


def test_a_crashed_mona_is_reported_with_the_size_it_built(tmp_path, monkeypatch) -> None:
    fake = tmp_path / "mona"
    fake.write_text(f"#!/bin/sh\ncat <<'END'\n{CUT_OFF}\nEND\nkill -SEGV $$\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}:/usr/bin:/bin")
    with pytest.raises(BackendError, match=r"MONA crashed \(SIGSEGV\) while printing its "
                                           r"automaton of 3 states, 5 BDD nodes"):
        mona_output(read_formula("G(a -> F b)"), timeout=10)
