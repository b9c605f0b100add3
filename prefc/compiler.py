"""The compiler as pure functions: source → checked spec → (MDP, PDFA). The CLI wraps these.

    >>> from prefc import compile_file
    >>> compiled = compile_file("examples/garden.pref")
    >>> compiled.pdfa.n_states, compiled.mdp.n_states
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from prefc.base.choices import (
    DEFAULT_ALPHABET,
    DEFAULT_COMPLETION,
    DEFAULT_LTLF_BACKEND,
    DEFAULT_MAX_PDFA_STATES,
    DEFAULT_MAX_PRODUCT_STATES,
    DEFAULT_MAX_STATES,
    DEFAULT_SEMANTICS,
    AlphabetKind,
)
from prefc.base.diagnostics import Diagnostic, PrefcError
from prefc.base.source import SourceFile
from prefc.lang import ast
from prefc.lang.loader import Parse, load_items, read_source
from prefc.lang.syntax import parse_with_recovery
from prefc.logic.alphabet import Letter, SymbolicPowerset, powerset_alphabet
from prefc.logic.budget import EDGES_PER_STATE, TranslationTooLarge, translation_limits
from prefc.mdp.explicit import ExplicitMDP
from prefc.preference.order import Order, resolve
from prefc.preference.pdfa import PDFA, PdfaTooLarge
from prefc.spec.check import CheckedSpec, check
from prefc.spec.model import SymbolicModel, check_model
from prefc.spec.names import Declarations

MAX_POWERSET_ATOMS = 16  # beyond this many props the powerset stays symbolic (guards)
DFA_CACHE_SIZE = 512  # goal DFAs kept across compiles in one process (the language server)


@dataclass
class Options:
    """Command-line settings; None means: take the spec's own option or the default."""

    semantics: str | None = None
    completion: str | None = None
    alphabet: str | None = None  # "powerset" | "singletons": override the spec's alphabet
    ltlf_backend: str = DEFAULT_LTLF_BACKEND
    overrides: dict[str, str] = field(default_factory=dict)  # -D NAME=VALUE
    max_states: int = DEFAULT_MAX_STATES
    max_product_states: int = DEFAULT_MAX_PRODUCT_STATES
    max_pdfa_states: int = DEFAULT_MAX_PDFA_STATES


@dataclass
class Compiled:
    name: str  # the spec's name: its file stem
    path: str
    spec: CheckedSpec
    model: SymbolicModel | None  # the checked `mdp` block
    order: Order
    pdfa: PDFA | None  # None only when compiled with with_pdfa=False
    mdp: ExplicitMDP | None
    diagnostics: list[Diagnostic]  # warnings and notes of every stage
    timings: dict[str, float]  # seconds per stage
    options: Options = field(default_factory=Options)  # what it was compiled with
    derived: dict[str, object] = field(default_factory=dict, repr=False)  # e.g. the product


class _Timer:
    def __init__(self) -> None:
        self.times: dict[str, float] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.times[name] = self.times.get(name, 0.0) + time.perf_counter() - start


@dataclass(frozen=True)
class FrontEnd:
    """The stages that read and check a spec; the language server passes memoising ones."""

    parse: Parse = parse_with_recovery
    check_model: Callable[[Declarations, Mapping[str, str]], SymbolicModel | None] = check_model


def load_spec(source: SourceFile, parse: Parse = parse_with_recovery) -> CheckedSpec:
    """Parse (with imports) and check the preference part."""
    from prefc.lang.spec_format import ReaderWarnings

    items = load_items(source, parse)
    spec = check(ast.ItemList([i for i in items if not isinstance(i, ReaderWarnings)],
                              getattr(items, "diagnostics", ()), getattr(items, "broken", ()),
                              getattr(items, "source", source), getattr(items, "imports", ())))
    for i in items:
        if isinstance(i, ReaderWarnings):  # a foreign format's reader (the authors' .spec)
            spec.diagnostics[:0] = i.diagnostics
    return spec


def compile_source(source: SourceFile, options: Options | None = None, *,
                   with_mdp: bool = True, with_pdfa: bool = True,
                   front: FrontEnd | None = None) -> Compiled:
    """Compile one spec; raises PrefcError carrying every diagnostic on failure."""
    options = options or Options()
    front = front or FrontEnd()
    timer = _Timer()
    with timer.stage("parse+check"):
        spec = load_spec(source, front.parse)
        model = front.check_model(spec.declarations, options.overrides)
    diagnostics = [*spec.diagnostics, *(model.diagnostics if model is not None else ())]
    mdp: ExplicitMDP | None = None
    if model is not None and model.valuation_space > options.max_states:
        diagnostics.append(Diagnostic.warning(
            "W0501", f"the variables' ranges admit up to {model.valuation_space:,} states, "
            f"more than --max-states {options.max_states:,}: exploration stops there if "
            f"that many are reachable (widest: {model.widest_variables()})", model.anchor,
            help="raise --max-states N if the model is meant to be that large"))
    if model is not None and (with_mdp or options.alphabet is None):
        from prefc.lang.prism import is_prism_path
        from prefc.mdp.build import build_explicit_mdp

        # a bare PRISM file need not terminate (it is compiled, not solved)
        with timer.stage("mdp"):
            mdp = build_explicit_mdp(model, options.max_states, notes=diagnostics,
                                     check_termination=not is_prism_path(source.path))
    alphabet = _alphabet(spec, mdp, options)
    semantics = options.semantics or str(spec.option("semantics", DEFAULT_SEMANTICS))
    completion = options.completion or str(spec.option("completion", DEFAULT_COMPLETION))
    with timer.stage("ltlf->dfa"):
        compile_dfa = _dfa_compiler(alphabet, options.ltlf_backend, spec,
                                    options.max_pdfa_states)
        completion_span = spec.options["completion"][1] if "completion" in spec.options else None
        order = resolve(spec.goals, spec.relations, compile_dfa, completion=completion,
                        completion_span=completion_span)
    diagnostics.extend(order.diagnostics)
    if not with_pdfa:
        return Compiled(Path(source.path).stem, source.path, spec, model, order, None, mdp,
                        diagnostics, timer.times, options)
    with timer.stage("pdfa"):
        from prefc.preference.pdfa import build_pdfa, fold_initial

        try:
            pdfa = fold_initial(build_pdfa(order.dfas, order.geq, order.goals, spec.atoms,
                                           semantics, options.max_pdfa_states))
        except PdfaTooLarge as exc:
            raise PrefcError([_pdfa_too_large(spec, exc)]) from None
    return Compiled(Path(source.path).stem, source.path, spec, model, order, pdfa, mdp, diagnostics,
                    timer.times, options)


def _pdfa_too_large(spec: CheckedSpec, exc: PdfaTooLarge) -> Diagnostic:
    """E0403 at the first goal: how far the PDFA got, and what to change."""
    goals = len(spec.goals)
    if exc.what == "states":
        message = (f"the PDFA of {goals} goals has more than {exc.limit:,} states (stopped "
                   f"at {exc.size:,})")
        help = "raise --max-pdfa-states N, or use fewer goals (the PDFA is their product)"
    elif exc.what == "edges":
        message = (f"the PDFA of {goals} goals has more than {exc.limit:,} guarded edges "
                   f"(stopped at {exc.size:,})")
        help = (f"raise --max-pdfa-states N (the PDFA may have {EDGES_PER_STATE}×N guarded "
                "edges), or use fewer goals (the PDFA is their product)")
    else:
        message = (f"the preference over {goals} goals has {exc.size:,} distinct most-"
                   f"preferred goal sets, more than the {exc.limit:,} its graph can hold")
        help = ("order more of the goals in `prefer` (incomparable goals make every subset "
                "its own node), or merge goals into one")
    return Diagnostic.error("E0403", message, spec.goals[0].span if spec.goals else None,
                            help=help)


def _dfa_too_large(spec: CheckedSpec, formula: object, exc: TranslationTooLarge
                   ) -> Diagnostic:
    """E0403 at the goal whose translation outgrew the limit (the first goal for a formula
    of merged goals or of the completion)."""
    goal = next((g for g in spec.goals if g.formula == formula), None)
    name = f"goal `{goal.name}`" if goal is not None else "a goal of the preference"
    anchor = goal or (spec.goals[0] if spec.goals else None)
    if exc.what == "states":
        message = (f"the DFA of {name} has more than {exc.limit:,} states (stopped at "
                   f"{exc.size:,})")
    else:
        message = (f"the DFA of {name} has more than {exc.limit:,} guarded edges (stopped "
                   f"at {exc.size:,})")
    help = (f"raise --max-pdfa-states N (a goal's translation may use N states and "
            f"{EDGES_PER_STATE}×N guarded edges), or split the goal into smaller goals")
    return Diagnostic.error("E0403", message, anchor.span if anchor is not None else None,
                            help=help)


def compile_file(path: str | Path, options: Options | None = None, *,
                 with_mdp: bool = True) -> Compiled:
    return compile_source(read_source(path), options, with_mdp=with_mdp)


def check_file(path: str | Path, options: Options | None = None) -> list[Diagnostic]:
    """Every diagnostic of a full compile (errors included); never raises PrefcError."""
    try:
        return compile_file(path, options).diagnostics
    except PrefcError as exc:
        return exc.diagnostics


def _alphabet(spec: CheckedSpec, mdp: ExplicitMDP | None, options: Options
              ) -> tuple[Letter, ...] | SymbolicPowerset:
    atoms = spec.atoms
    kind = options.alphabet
    if kind is None and mdp is not None:
        return tuple(mdp.alphabet)
    if kind is None and spec.alphabet is not None:
        kind = spec.alphabet.kind.name
        if kind == "letters":
            letters: list[Letter] = []
            for lit in spec.alphabet.letters:
                letter = frozenset(p.name for p in lit.props)
                if letter not in letters:
                    letters.append(letter)
            if not letters:  # no trace at all: every goal would be dropped
                raise PrefcError([Diagnostic.error(
                    "E0209", "the alphabet has no letters, so no trace exists",
                    spec.alphabet.span, help="list at least one letter, e.g. `alphabet { {} };`")])
            return tuple(letters)
    kind = kind or DEFAULT_ALPHABET
    if kind == AlphabetKind.SINGLETONS:
        return (frozenset(), *(frozenset((a,)) for a in atoms))
    if len(atoms) > MAX_POWERSET_ATOMS:
        if mdp is None:  # no letter is enumerated: automata and PDFA carry guards
            return SymbolicPowerset(tuple(sorted(atoms)))
        span = spec.alphabet.span if spec.alphabet is not None else None
        raise PrefcError([Diagnostic.error(
            "E0401", f"the powerset of {len(atoms)} props has 2^{len(atoms)} letters, too "
            "many to match against the MDP's letters", span,
            help="drop `--alphabet powerset`: with an MDP its own letters are the alphabet")])
    return powerset_alphabet(atoms)


_DFAS: OrderedDict = OrderedDict()  # (formula, alphabet, backend) -> DFA, least recent first


def _dfa_compiler(alphabet: tuple[Letter, ...] | SymbolicPowerset, backend: str,
                  spec: CheckedSpec, max_states: int):
    """Goal → DFA, memoised across compiles by the formula, the alphabet, the backend and
    the limit (a pure function of the four; the language server recompiles on every
    keystroke). Every automaton of a translation keeps within ``max_states`` states and
    EDGES_PER_STATE times as many guarded edges, else E0403 at the goal."""
    from prefc.logic.mona import BackendError, ltlf_to_dfa_backend, symbolic_backend

    max_edges = EDGES_PER_STATE * max_states

    def compile_dfa(formula):
        key = (formula, alphabet, backend, max_states)
        if key in _DFAS:
            _DFAS.move_to_end(key)
            return _DFAS[key]
        try:
            with translation_limits(max_states, max_edges) as limits:
                if isinstance(alphabet, SymbolicPowerset):
                    dfa = symbolic_backend(formula, alphabet.atoms, backend)
                    limits.check(dfa.n_states, dfa.n_edges)
                else:
                    dfa = ltlf_to_dfa_backend(formula, alphabet, backend=backend)
                    limits.check(dfa.delta.shape[0])
        except TranslationTooLarge as exc:
            raise PrefcError([_dfa_too_large(spec, formula, exc)]) from None
        except BackendError as exc:
            raise PrefcError([Diagnostic.error(
                "E0402", f"LTLf backend `{backend}` failed: {exc}",
                help="install MONA (`apt-get install mona`) and `pip install "
                     "\"prefc[mona]\"`, or use the default --ltlf-backend native")]
            ) from None
        _DFAS[key] = dfa
        if len(_DFAS) > DFA_CACHE_SIZE:
            _DFAS.popitem(last=False)
        return dfa

    return compile_dfa
