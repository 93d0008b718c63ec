/* specs/philosophers-live.esm in Promela (N = 3): philosopher 0 (Lefty) takes its right fork
 * first, so there is no deadlock; with liveness claims for tests/test_spin_ltl.py.
 * Process ids: Lefty 0, Phil 1..N-1, Fork N..2N-1 (as in tests/promela/philosophers.pml).
 */
#define N 3

mtype = { pick, put };

chan take[N*N] = [0] of { mtype };
chan drop[N*N] = [0] of { mtype };

active proctype Lefty() {
Thinking: if :: take[0*N + 1]!pick -> goto HasRight fi;
HasRight: if :: take[0*N + 0]!pick -> goto Eating   fi;
Eating:   if :: drop[0*N + 1]!put  -> goto HasLeft  fi;
HasLeft:  if :: drop[0*N + 0]!put  -> goto Thinking fi
}

#define ME     (_pid)
#define LEFT   (ME)
#define RIGHT  ((ME + 1) % N)

active [N-1] proctype Phil() {
Thinking: if :: take[ME*N + LEFT]!pick  -> goto HasLeft  fi;
HasLeft:  if :: take[ME*N + RIGHT]!pick -> goto Eating   fi;
Eating:   if :: drop[ME*N + LEFT]!put   -> goto HasRight fi;
HasRight: if :: drop[ME*N + RIGHT]!put  -> goto Thinking fi
}

#define F      (_pid - N)
#define OWNER  (F)
#define OTHER  ((F + N - 1) % N)

active [N] proctype Fork() {
Free:    if
         :: take[OWNER*N + F]?pick -> goto ByOwner
         :: take[OTHER*N + F]?pick -> goto ByOther
         fi;
ByOwner: if :: drop[OWNER*N + F]?put -> goto Free fi;
ByOther: if :: drop[OTHER*N + F]?put -> goto Free fi
}

ltl lefty_eats { [] <> Lefty@Eating }
ltl phil1_eats { [] <> Phil[1]@Eating }
ltl someone_eats { [] <> (Lefty@Eating || Phil[1]@Eating || Phil[2]@Eating) }
