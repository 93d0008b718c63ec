/* specs/quadruped-wave.esm (N = 4) and specs/hexapod-wave.esm (N = 6) in Promela, to
 * cross-check esm's state counts.
 *
 * Leg i is process _pid i; the controller is one process whose activities Ask[j], Got[j] are
 * the labels Ask_j, Got_j (unrolled by the preprocessor). Each basic action is one option of
 * the `if` at its source label: one statement, then a jump to the destination, so one SPIN
 * transition per ESM step. A guarded send `[g] c!m` sends `m` when g holds and NONE (which
 * no leg receives) otherwise, so the guard is part of the rendezvous' executability.
 *
 * Run:  spin -DN=4 -o1 -o2 -o3 -a wave.pml && gcc -DNOREDUCE -o pan pan.c && ./pan -m100000
 * SPIN stores 28 states for N = 4 and 42 for N = 6, as esm finds.
 */
#ifndef N
#define N 4
#endif

mtype = { S, T, alpha, NONE };

chan m[N] = [0] of { mtype };
chan c[N] = [0] of { mtype };

active [N] proctype Leg() {
in_S: if
      :: c[_pid]?alpha -> goto in_T
      :: m[_pid]!S -> goto in_S
      fi;
in_T: if
      :: true -> goto in_S                    /* beta[i] */
      :: m[_pid]!T -> goto in_T
      fi
}

/* Ask[j] -> Got[j] : m[prev]?y[prev];  Got[j] -> Ask[j] : [y[prev] = T];
   Got[j] -> Ask[next] : [y[prev] = S] c[j]!alpha[j] */
#define STAGE(j, prev, next) \
Ask_##j: if :: m[prev]?y[prev] -> goto Got_##j fi; \
Got_##j: if \
         :: y[prev] == T -> goto Ask_##j \
         :: c[j]!((y[prev] == S) -> alpha : NONE) -> goto Ask_##next \
         fi;

active proctype Controller() {
  mtype y[N] = S;
#if N == 4
  STAGE(0, 3, 1)
  STAGE(1, 0, 2)
  STAGE(2, 1, 3)
  STAGE(3, 2, 0)
#elif N == 6
  STAGE(0, 5, 1)
  STAGE(1, 0, 2)
  STAGE(2, 1, 3)
  STAGE(3, 2, 4)
  STAGE(4, 3, 5)
  STAGE(5, 4, 0)
#endif
}
