"""Preference DFA (Definition 9, Algorithm 1 of the paper; DESIGN.md §4–5).

The dataclass below is the interface later stages read; ``build_pdfa`` constructs it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from prefc.explicit import Letter


@dataclass(frozen=True)
class GoalInfo:
    name: str  # after merging: the first member's name, or e.g. "p1|p2"; "completion" if added
    formula: str  # fully parenthesised LTLf text
    members: tuple[str, ...]  # declared goals merged into this one


@dataclass
class PDFA:
    atoms: tuple[str, ...]
    alphabet: tuple[Letter, ...]
    goals: tuple[GoalInfo, ...]
    delta: np.ndarray  # int32 (n_states, n_letters)
    initial: int
    accepts: tuple[frozenset[int], ...]  # per state: indices of goals satisfied there
    node_of: np.ndarray  # int32 (n_states,): preference-graph node; -1: no non-empty word
    nodes: tuple[frozenset[frozenset[int]], ...]  # per node: the MP sets of its states
    edges: tuple[tuple[int, int], ...]  # (worse, better), full relation, no self-loops

    @property
    def n_states(self) -> int:
        return int(self.delta.shape[0])

    @property
    def n_nodes(self) -> int:
        return len(self.nodes)
