/* Two small machines with liveness claims (tests/test_spin_ltl.py has the same system in ESM):
 * A toggles S/T but may idle forever between S and S2; B flips Lo/Hi (U and V are SPIN's
 * until and release, so they cannot be labels in a claim). `b_flips` and `a_returns` hold
 * under weak fairness only; `a_lifts` fails with and without it (A idles, moving). */
active proctype A() {
S:  if
    :: true -> goto T
    :: true -> goto S2
    fi;
S2: if :: true -> goto S fi;
T:  if :: true -> goto S fi
}

active proctype B() {
Lo: if :: true -> goto Hi fi;
Hi: if :: true -> goto Lo fi
}

ltl b_flips { [] <> B@Hi }
ltl a_lifts { [] <> A@T }
ltl a_returns { [] (A@T -> <> (A@S || A@S2)) }
ltl a_idles_forever { <> [] ! A@T }
