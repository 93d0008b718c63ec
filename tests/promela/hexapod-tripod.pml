/* specs/hexapod-tripod.esm in Promela, to cross-check esm's state count.
 *
 * Leg i (ring order L1, L2, L3, R3, R2, R1) is process _pid i; the controller's activities
 * Ask[j], Got[j], Lift[j] are labels Ask_j, Got_j, Lift_j. Each basic action is one option of
 * the `if` at its source label: one statement, then a jump to the destination, so one SPIN
 * transition per ESM step.
 *
 * Run:  spin -o1 -o2 -o3 -a hexapod-tripod.pml && gcc -DNOREDUCE -o pan pan.c && ./pan -m100000
 * SPIN stores 112 states, as esm finds.
 */
#define N 6

mtype = { S, T, alpha };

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

/* Ask[j] -> Got[j] : m[j]?y[j];  Got[j] -> Ask[j] : [y[j] = T];  Got[j] -> NEXT : [y[j] = S] */
#define ASK(j, next) \
Ask_##j: if :: m[j]?y[j] -> goto Got_##j fi; \
Got_##j: if \
         :: y[j] == T -> goto Ask_##j \
         :: y[j] == S -> goto next \
         fi;
/* Lift[j] -> NEXT : c[j]!alpha[j] */
#define LIFT(j, next) \
Lift_##j: if :: c[j]!alpha -> goto next fi;

active proctype Controller() {
  mtype y[N] = S;
  goto Ask_1;              /* the initial activity is Ask[1]; a jump, not a step */
  ASK(0, Ask_2)  ASK(2, Ask_4)  ASK(4, Lift_1)
  ASK(1, Ask_3)  ASK(3, Ask_5)  ASK(5, Lift_0)
  LIFT(0, Lift_2)  LIFT(2, Lift_4)  LIFT(4, Ask_0)
  LIFT(1, Lift_3)  LIFT(3, Lift_5)  LIFT(5, Ask_1)
}
