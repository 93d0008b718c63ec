/* The biped of specs/biped.esm (seed, chapter 8.2) in Promela, with liveness claims.
 *
 * One process per ESM; each activity is a label, each basic action one option of the `if`
 * at that label, whose first (and only) statement is the action itself, followed by a jump
 * to the destination activity. Channels are rendezvous ([0]) channels, so a send and its
 * receive are one step, as in the ESM product. A guarded send `[g] c!m` is written as the
 * send of `m` when g holds and of `NONE` (which nobody receives) otherwise: the guard is then
 * part of the send's executability, with no intermediate state.
 *
 * This copy adds the linear-time properties of specs/biped-live.esm as `ltl` claims, for
 * tests/test_spin_ltl.py:  spin -a biped-live.pml && gcc -DNOREDUCE -o pan pan.c &&
 * ./pan -a -N left_lifts   (add -f for SPIN's weak fairness, which is per process).
 */
mtype = { S_E, T_E, S_D, T_D, alpha_E, alpha_D, NONE };

chan m_E = [0] of { mtype };
chan c_E = [0] of { mtype };
chan m_D = [0] of { mtype };
chan c_D = [0] of { mtype };

active proctype P_E() {
in_S_E: if
     :: c_E?alpha_E -> goto in_T_E
     :: m_E!S_E -> goto in_S_E
     fi;
in_T_E: if
     :: true -> goto in_S_E           /* beta_E */
     :: m_E!T_E -> goto in_T_E
     fi
}

active proctype P_D() {
in_S_D: if
     :: c_D?alpha_D -> goto in_T_D
     :: m_D!S_D -> goto in_S_D
     fi;
in_T_D: if
     :: true -> goto in_S_D           /* beta_D */
     :: m_D!T_D -> goto in_T_D
     fi
}

active proctype CONTROLADOR() {
  mtype y_E = S_E;
  mtype y_D = S_D;
L1: if
    :: m_E?y_E -> goto L2
    fi;
L2: if
    :: y_E == T_E -> goto L1
    :: c_D!((y_E == S_E) -> alpha_D : NONE) -> goto L3
    fi;
L3: if
    :: m_D?y_D -> goto L4
    fi;
L4: if
    :: y_D == T_D -> goto L3
    :: c_E!((y_D == S_D) -> alpha_E : NONE) -> goto L1
    fi
}

ltl left_lifts { [] <> P_E@in_T_E }
ltl right_lands { [] (P_D@in_T_D -> <> P_D@in_S_D) }
ltl left_lifts_if_legs_land { ([] (P_D@in_T_D -> <> P_D@in_S_D) && [] (P_E@in_T_E -> <> P_E@in_S_E))
                              -> [] <> P_E@in_T_E }
ltl alternate { [] (P_D@in_T_D -> ((! P_E@in_T_E) U P_D@in_S_D) || [] ! P_E@in_T_E) }
