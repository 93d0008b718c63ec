"""Names that SPIN, pan.c or the C compiler give a meaning of their own, used for every kind of
esm name (machines, variables, activities, channels, events, properties, shared variables),
through `esm export --promela`: SPIN and gcc accept the file, and SPIN finds esm's states,
transitions, deadlocks and verdicts (tests/test_export_promela.py's cross-check). One function,
esm.export.names, gives every identifier: it keeps safe names as they are. Skipped without
`spin` or `gcc`."""
from __future__ import annotations

import re
import subprocess

import pytest
from test_export_promela import GCC, SPIN, Pan, _agree

import esm
from esm.export.names import PromelaNames, is_reserved
from esm.export.promela import to_promela

pytestmark = pytest.mark.skipif(SPIN is None or GCC is None, reason="needs `spin` and `gcc` on PATH")

# The process form: a machine per proctype, its variables locals, its activities labels,
# handshakes rendezvous channels; `tmp_0` beside the hidden temporaries of a swap; `SYNC` both
# a machine and another machine's variable; `cα` beside `c_`; `U`, `V`, `W`, `X` in properties.
PROCESSES = """
esm char {
  activity switch : {auto, BASE, WS} = auto
  data long : 0..2 = 0
  data struct : 0..2 = 1
  data SYNC : 0..1 = 0
  data tmp_0 : 0..3 = 0
  data c_ : 0..1 = 0
  data cα : 0..1 = 0
  channels errno, VECTORSZ
  events get_priority, product
  actions {
    auto -> BASE : get_priority[long : struct, struct : long, tmp_0 : (tmp_0 + 1) % 4]
    BASE -> WS : errno!long
    WS -> auto : [c_ = 0] product[cα : 1 - cα, SYNC : 1 - SYNC]
    WS -> WS : [tmp_0 = 3] VECTORSZ?c_
  }
}
esm SYNC {
  activity EOF : {trace, notrace, W} = trace
  data uchar : 0..2 = 0
  data NULL : 0..1 = 0
  data _p : 0..1 = 0
  data _t : 0..1 = 0
  data U : 0..2 = 0
  data V : 0..1 = 0
  channels errno, VECTORSZ
  events show
  actions {
    trace -> notrace : errno?uchar
    notrace -> W : show[U : uchar, _p : 1 - _p, _t : _p]
    W -> trace : [NULL = 0] VECTORSZ!V
    W -> trace : show[V : 1 - V]
  }
}
esm X {
  activity X : {V, W} = V
""" + "".join(f"  data {name} : 0..1 = 0\n" for name in
              "ASYNC show trace notrace get_priority auto BASE WS EOF".split()) + """  events U
  actions { V -> W : U[ASYNC : 1 - ASYNC, show : ASYNC, trace : 1 - trace]
            W -> V : [notrace + get_priority + auto + BASE + WS + EOF = 0] }
}
system sys = char || SYNC || X
property U : always char.long <= 2 and SYNC.U <= 2
property W : always (SYNC@W -> SYNC.U = SYNC.uchar)
property X : always eventually char@auto
property errno : reachable SYNC.U = 2 and X.ASYNC = 1
property V : always (char@BASE -> next (char@WS or char@BASE))
property notrace : always (X@W -> next X@V)
property show : always (X.show = 1 -> X.ASYNC = 1) and X.trace <= 1
"""

# The product form (shared variables, update blocks, `end`): `product` is a shared variable,
# `busy` another (beside the label `busy`), `_p` a shared array.
PRODUCT = """
shared product : 0..2 = 0
shared busy : bool = false
shared _p[0..1] : 0..1 = 0
shared NULL : 0..1 = 0
esm long {
  activity switch : {auto, X} = auto
  actions { auto -> X : { product := (product + 1) % 3, _p[0] := 1 - _p[0], NULL := _p[0] }
            X -> auto : [product != 1] { busy := not busy } }
}
esm U {
  activity W : {EOF, struct} = EOF
  actions { EOF -> struct : [_p[0] = 1] { _p[1] := 1 - _p[1] }
            struct -> EOF : [NULL = 0] }
}
system sys = long || U
end product = 2
property busy_ : always product <= 2
property end_valid : reachable _p[1] = 1 and busy
property V : always (long@X -> next (long@X or long@auto))
"""


@pytest.mark.parametrize("src", [PROCESSES, PRODUCT], ids=["process-form", "product-form"])
def test_spin_and_gcc_accept_hostile_names_and_agree_with_esm(src, tmp_path):
    system = esm.loads(src, "hostile.esm").system()
    _agree(system, tmp_path)  # spin -a and gcc succeed; states, transitions, verdicts are esm's


def test_safe_names_are_kept_and_reserved_ones_renamed():
    pml = to_promela(esm.loads(PROCESSES, "hostile.esm").system())
    assert "active proctype e_char()" in pml and "active proctype e_SYNC()" in pml
    assert "active proctype e_X()" in pml and "ltl e_U" in pml
    assert "byte tmp_0 = 0;" in pml  # the user's variable keeps its name; the temporaries move
    hidden = re.findall(r"^hidden int (\w+);", pml, re.M)
    assert hidden and "tmp_0" not in hidden
    assert "bit c_ = 0;" in pml and "bit c_u3b1 = 0;" in pml  # cα beside c_, both kept apart


def test_one_identifier_per_name_whatever_the_order():
    names = PromelaNames()
    names.expect(["c_", "Leg_3"])
    first = [names.get("variable", n) for n in ["cα", "c_u3b1", "Leg[3]", "Leg_3", "c_", "_", "char"]]
    assert first == ["c_u3b1", "c_u3b1_2", "Leg_3_2", "Leg_3", "c_", "e", "e_char"]
    assert len(set(first)) == len(first)
    assert names.get("variable", "cα") == "c_u3b1"  # asked again: the same


def test_locals_avoid_every_global_and_the_macros_pan_defines_for_proctypes():
    names = PromelaNames()
    assert names.proctype("Foo") == "Foo"
    assert names.get("variable", "Foo", "Bar") == "Foo_2"  # a local named like a proctype
    assert names.get("variable", "PFoo", "Bar") == "PFoo_2"  # pan.h: #define PFoo ((P0 *)_this)
    assert names.get("variable", "x", "Bar") == names.get("variable", "x", "Baz") == "x"


def test_every_object_macro_of_pan_c_is_reserved(tmp_path):
    """The compiler's macros where pan.c is compiled (a field named as one is replaced): all
    are reserved, so the list in esm.export.names is the one this machine needs."""
    pml = to_promela(esm.loads(PROCESSES, "hostile.esm").system())
    pan = Pan(pml, tmp_path)
    own = {"P" + name for name in re.findall(r"^active proctype (\w+)\(", pml, re.M)}  # pan.h's, per proctype
    macros = set()
    for flags in ([], ["-DNOCLAIM"], ["-DNFAIR=8"], ["-DBITSTATE"], ["-DCOLLAPSE"], ["-DSAFETY"]):
        out = subprocess.run([GCC, "-E", "-dM", "-DNOREDUCE", *flags, "pan.c"], cwd=pan.dir,
                             capture_output=True, text=True, check=True).stdout
        macros |= set(re.findall(r"^#define ([A-Za-z_]\w*)(?![\w(])", out, re.M))
    assert sorted(m for m in macros - own if not is_reserved(m)) == []
