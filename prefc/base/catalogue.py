"""The catalogue of diagnostic codes: title, explanation and exit class, in one place.

Codes are grouped by stage: E00xx input, E01xx syntax, E02xx names and checks, E03xx the
preference order, E04xx LTLf and automata, E05xx the MDP, E06xx product and solving,
E07xx backends. Warnings use W and notes N with the same stage digits.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from enum import IntEnum

from prefc.base.diagnostics import Diagnostic


class ExitClass(IntEnum):
    """The process exit code a diagnostic leads to."""

    OK = 0
    SPEC = 1  # errors in the spec or the query
    USAGE = 2  # usage or I/O
    FAILURE = 3  # a backend or solver failed


@dataclass(frozen=True)
class Entry:
    title: str
    text: str  # shown by `prefc explain CODE`
    exit: ExitClass = ExitClass.SPEC


CATALOGUE: dict[str, Entry] = {
    "E0001": Entry(
        "cannot read input",
        "The file does not exist or cannot be read.",
        ExitClass.USAGE,
    ),
    "E0002": Entry("input is not UTF-8", "Spec files must be UTF-8 encoded text.", ExitClass.USAGE),
    "E0101": Entry("unexpected character", "The lexer met a character that starts no token."),
    "E0102": Entry("unexpected token", "The parser met a token that cannot stand here."),
    "E0103": Entry("unexpected end of input", "The file ended inside a construct; close it."),
    "E0104": Entry("nesting too deep", "Expressions nest deeper than prefc allows (200 levels; "
                   "a chain `a & b & ...` counts one level per operand)."),
    "E0105": Entry("malformed .prefltlf file", "Header `prefltlf N`, N formulas, then `op, i, j`."),
    "E0106": Entry("missing `;`", "A declaration or statement ends with `;`; one is missing "
                   "just after the token shown."),
    "E0201": Entry("undeclared name", "A name is used but never declared (prop, goal, def, ...)."),
    "W0201": Entry(
        "action used by one module only",
        "An action named by a single module, close to an action of another module, is likely a"
        " misspelt synchronising action; as written it is an action of its own.",
    ),
    "E0202": Entry("duplicate declaration", "Each name may be declared once across all imports."),
    "E0203": Entry("wrong number of arguments", "A macro is called with a different arity."),
    "E0204": Entry("recursive macro", "Macros may not call themselves, directly or not."),
    "E0205": Entry(
        "import not found",
        "`std/...` reads the standard library; other paths are relative to the importing file.",
    ),
    "E0206": Entry("import cycle", "Files import each other in a cycle."),
    "E0207": Entry(
        "wrong kind of expression",
        "Temporal operators belong in goals and defs; arithmetic and comparisons in props and the"
        " MDP.",
    ),
    "E0208": Entry(
        "bad option",
        "Options: semantics = MaxAE|MaxEA|MaxAA|AE|EA|AA; completion = worst|incomparable|error.",
    ),
    "E0209": Entry("bad alphabet", "Letters of an explicit alphabet must name declared props."),
    "E0210": Entry("no goals", "A spec needs at least one goal to prefer over."),
    "E0211": Entry("constant has no value", "Give it a value in the spec or with -D NAME=VALUE."),
    "E0212": Entry("bad -D override", "Overrides are NAME=VALUE for a declared constant."),
    "E0213": Entry("name used as the wrong kind", "E.g. a goal used where a prop is expected."),
    "E0214": Entry(
        "reserved name",
        "F, G, X, WX (and stacks of them like GF) are LTLf operators and true, false, last "
        "constants wherever an expression is read; they cannot name a prop, goal, constant, "
        "variable, module or state.",
    ),
    "E0215": Entry("imports nested too deep", "A chain of imports is more than 64 files deep."),
    "E0301": Entry("strict preference inside a cycle", "`a > b` while the closure gives b >= a."),
    "E0302": Entry(
        "asserted incomparability contradicted",
        "`a <> b` while the closure orders them.",
    ),
    "E0303": Entry(
        "equal goals strictly ordered",
        "Two goals have the same language but one is declared strictly better.",
    ),
    "E0304": Entry(
        "goals do not cover every trace",
        "With `completion = error` every non-empty trace must satisfy some goal.",
    ),
    "E0305": Entry(
        "too many objectives",
        "The strong ordering has exponentially many increasing sets; use weak or weak*, or raise "
        "--max-objectives.",
    ),
    "W0301": Entry(
        "unsatisfiable goal",
        "No non-empty trace over the alphabet satisfies the goal.",
    ),
    "W0302": Entry(
        "completion goal added",
        "The goals leave some traces uncovered; the goal !(g1 | ... | gn) is added and ranked by "
        "`completion`.",
    ),
    "W0303": Entry("goal not in the preference", "The goal is incomparable to every other goal."),
    "W0304": Entry("option of prefltlf2pdfa not read", "A .spec option whose meaning differs "
                   "in prefc; prefc's own setting applies."),
    "N0301": Entry(
        "indifferent goals merged",
        "Indifferent goals become one goal, their disjunction.",
    ),
    "E0401": Entry(
        "alphabet too large",
        "`--alphabet powerset` over more than 16 props of an MDP spec lists too many letters; "
        "the MDP's own letters (the default) or a declared alphabet need no powerset.",
    ),
    "E0402": Entry(
        "LTLf backend failed",
        "The external LTLf backend (MONA) failed or is absent.",
        ExitClass.FAILURE,
    ),
    "E0403": Entry(
        "PDFA too large",
        "The PDFA is the product of the goals' DFAs, so it can grow exponentially with the "
        "number of goals; it exceeds --max-pdfa-states, or the preference has more distinct "
        "most-preferred goal sets than its graph can hold (4,096). One goal's translation "
        "is held to the same limit: each automaton it builds (progression states, the "
        "products of its conjuncts), and the PDFA of guards too, has at most --max-pdfa-states "
        "states and five times as many guarded edges, so a goal whose DFA explodes stops "
        "early, at the goal.",
    ),
    "E0501": Entry("type error", "Boolean where Boolean is needed, numbers where numbers are."),
    "W0503": Entry(
        "beyond PRISM's 32-bit integers",
        "prefc's integers are 64-bit (overflow is an error); PRISM's are 32-bit, so values past "
        "2^31 mean something else there.",
    ),
    "W0502": Entry(
        "equality of doubles",
        "prefc folds constant double arithmetic exactly; PRISM computes in binary64, so `=` on "
        "doubles can differ.",
    ),
    "E0502": Entry(
        "probabilities do not sum to 1",
        "A command's branch probabilities must sum to 1 in every state where its guard holds.",
    ),
    "E0503": Entry("negative probability", "A branch probability evaluates below 0."),
    "E0504": Entry(
        "update leaves the variable's range",
        "An update assigns a value outside the declared range.",
    ),
    "E0505": Entry(
        "update of another module's variable",
        "A module may only update its own variables.",
    ),
    "E0506": Entry("deadlock", "A reachable state has no enabled action and is not terminal."),
    "E0507": Entry(
        "model is not terminating",
        "Some policy never reaches the terminating state: an end component avoids it.",
    ),
    "E0508": Entry("state space too large", "The reachable state space exceeds --max-states."),
    "E0509": Entry("evaluation error", "An expression cannot be evaluated (e.g. division by 0)."),
    "E0510": Entry(
        "overlapping environment commands",
        "More than one `[]` command of one module is enabled in a state.",
    ),
    "E0511": Entry("bad variable declaration", "Empty range or initial value out of range."),
    "E0512": Entry("variable updated twice", "A branch assigns the same variable twice."),
    "E0513": Entry("bad explicit MDP", "Unknown state, missing or repeated init, or bad label."),
    "E0514": Entry("no MDP", "This command needs a spec with an `mdp { }` block."),
    "W0501": Entry(
        "a large valuation space",
        "The variables' ranges admit more valuations than --max-states; exploration stops at "
        "--max-states if that many are reachable.",
    ),
    "E0515": Entry("unsupported PRISM construct", "The PRISM file uses a construct prefc does "
                   "not read (named in the message)."),
    "E0516": Entry("no preference", "A bare PRISM file can be checked and compiled, but "
                   "solving needs a preference: a .pref with `mdp from \"model.nm\" { ... }`, "
                   "props, goals and `prefer`."),
    "N0501": Entry("deadlock self-loop", "A PRISM model's state without enabled commands "
                   "loops on itself, as in PRISM and Storm."),
    "E0601": Entry("bad weights", "Weights are non-negative, one per objective, not all zero."),
    "E0602": Entry("infeasible query", "No policy meets the constraints."),
    "E0603": Entry("bad policy file", "The policy file does not fit this spec."),
    "E0604": Entry("bad query", "Constraints read `Zi >= 0.8` with objective names or indices."),
    "E0605": Entry(
        "letter missing from the PDFA",
        "The MDP produces a letter the PDFA's alphabet lacks; compile the PDFA over the MDP's "
        "letters (the default) or the powerset.",
    ),
    "E0607": Entry(
        "product too large",
        "The product of the MDP and the PDFA exceeds --max-product-states.",
    ),
    "W0601": Entry(
        "front stopped at the vertex limit",
        "The front reached --max-vertices before it was certified; it is within its reported "
        "gap of the true front.",
    ),
    "E0701": Entry(
        "backend unavailable",
        "The optional backend is not installed.",
        ExitClass.FAILURE,
    ),
    "E0702": Entry(
        "backend refused",
        "The backend does not support this request (e.g. Storm's symbolic engines, "
        "`--backend storm --storm-engine dd|hybrid`, answer only `--values`: they return no "
        "policy).",
        ExitClass.FAILURE,
    ),
    "E0703": Entry("backend failed", "The backend reported an error.", ExitClass.FAILURE),
    "E0606": Entry(
        "solver failure",
        "A solver (HiGHS, or prefc's own certification) failed to reach or certify an answer; "
        "please report it.",
        ExitClass.FAILURE,
    ),
}


def exit_class(diagnostics: Iterable[Diagnostic]) -> ExitClass:
    """The exit class of a run: the most severe class among its errors (OK without errors)."""
    return max((CATALOGUE[d.code].exit for d in diagnostics if d.is_error), default=ExitClass.OK)
