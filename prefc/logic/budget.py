"""A resource guard on one translation: every stage of LTLf → DFA (progression states, the
products of conjuncts, their edge arrays) stops as soon as an automaton it builds has more
states or guarded edges than the limits in force (``translation_limits``)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

EDGES_PER_STATE = 5  # the default edge limit: this many guarded edges per allowed state


class TranslationTooLarge(Exception):
    """An automaton of a translation outgrew a limit: ``what`` ("states" or "edges")
    reached ``size``, more than ``limit``."""

    def __init__(self, what: str, size: int, limit: int) -> None:
        super().__init__(f"{what}: more than {limit:,} (stopped at {size:,})")
        self.what, self.size, self.limit = what, size, limit


@dataclass(frozen=True)
class Limits:
    max_states: int | None = None
    max_edges: int | None = None

    def check(self, states: int, edges: int = 0) -> None:
        """Raise TranslationTooLarge if ``states`` or ``edges`` exceed the limits."""
        if self.max_states is not None and states > self.max_states:
            raise TranslationTooLarge("states", states, self.max_states)
        if self.max_edges is not None and edges > self.max_edges:
            raise TranslationTooLarge("edges", edges, self.max_edges)


NO_LIMITS = Limits()
_LIMITS: ContextVar[Limits] = ContextVar("translation_limits", default=NO_LIMITS)


def current_limits() -> Limits:
    """The limits in force (none by default)."""
    return _LIMITS.get()


@contextmanager
def translation_limits(max_states: int | None, max_edges: int | None) -> Iterator[Limits]:
    """Within the block, every translation stage respects these limits."""
    limits = Limits(max_states, max_edges)
    token = _LIMITS.set(limits)
    try:
        yield limits
    finally:
        _LIMITS.reset(token)
