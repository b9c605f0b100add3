"""A small spec that triggers each diagnostic code, for `prefc explain CODE` (a test checks
that every example really gives its code). The explanation shows prefc's own output for it,
help and fix included. An example is read as `example.pref` unless :data:`EXAMPLE_FILES`
names another file (e.g. a PRISM model); the codes of :data:`SOLVED` come from `prefc solve`,
so the example is compiled and then solved."""

from __future__ import annotations

EXAMPLES: dict[str, str] = {
    "E0101": "prop a;\ngoal g = F a $ a;\n",
    "E0102": "prop a;\ngoal g = F a &;\n",
    "E0103": "prop a;\ngoal g = F (a\n",
    "E0106": "prop a\ngoal g = F a;\n",
    "E0201": "prop orchid;\ngoal g = F orhcid;\n",
    "E0202": "prop a;\nprop a;\ngoal g = F a;\n",
    "E0203": "prop a;\ndef twice(x) = F (x & X F x);\ngoal g = twice(a, a);\n",
    "E0204": "prop a;\ndef loop(x) = F loop(x);\ngoal g = loop(a);\n",
    "E0207": "prop a;\ngoal g = F (a + 1);\n",
    "E0208": "prop a;\ngoal g = F a;\noptions { semantics = MaxEE; }\n",
    "E0209": "prop a;\ngoal g = F a;\nalphabet powerst;\n",
    "E0210": "prop a;\n",
    "E0213": "prop a;\ngoal g = F a;\ngoal h = F g;\nprefer { a > g; }\n",
    "E0214": "prop F;\ngoal g = G true;\n",
    "E0301": "prop a;\nprop b;\ngoal g = F a;\ngoal h = F b;\nprefer { g > h; h >= g; }\n",
    "E0302": "prop a;\nprop b;\ngoal g = F a;\ngoal h = F b;\nprefer { g > h; g <> h; }\n",
    "E0403": ("prop a; prop b; prop c; prop d; prop e; prop f; prop g; prop h; prop i;\n"
              "prop j; prop k; prop l; prop m;\n"
              + "".join(f"goal reach_{c} = F {c};\n" for c in "abcdefghijklm")
              + "alphabet singletons;\n"),
    "W0201": ("prop done = x = 1;\ngoal g = F done;\nmdp {\n  module robot {\n"
              "    x : [0..1] init 0;\n    [push] x = 0 -> (x'=1);\n    [psuh] x = 1 -> end;\n"
              "  }\n  module door {\n    open : bool init false;\n"
              "    [push] true -> (open'=true);\n  }\n}\n"),
    "W0303": "prop a;\nprop b;\nprop c;\ngoal g = F a;\ngoal h = F b;\ngoal k = F c;\n"
             "prefer { g > h; }\n",
    "E0516": ("mdp\nmodule coin\n  s : [0..2] init 0;\n"
              "  [flip] s = 0 -> 0.5 : (s'=1) + 0.5 : (s'=2);\nendmodule\n"
              "label \"heads\" = s = 1;\n"),
}

EXAMPLE_FILES: dict[str, str] = {"E0516": "coin.nm"}
SOLVED = frozenset({"E0516"})
