/* specs/philosophers.esm in Promela, to cross-check esm's state count.
 *
 * N philosophers (_pid 0..N-1) and N forks (_pid N..2N-1). Phil i's left fork is fork i, its
 * right fork fork (i+1)%N. take[p*N + f] and drop[p*N + f] are the rendezvous channels between
 * Phil p and Fork f, as take[p, f] and drop[p, f] in the ESM. Each activity is a label, each
 * basic action one option of the `if` at that label: one statement (the handshake), then a
 * jump to the destination activity, so one SPIN transition per ESM step.
 *
 * Run:  spin -o1 -o2 -o3 -a philosophers.pml && gcc -DNOREDUCE -o pan pan.c && ./pan -E -m100000
 * (-E: do not stop at the deadlock, an "invalid end state" for SPIN; explore everything.)
 * For N = 3 SPIN stores 26 states, as esm's full exploration finds.
 */
#ifndef N
#define N 3
#endif

mtype = { pick, put };

chan take[N*N] = [0] of { mtype };
chan drop[N*N] = [0] of { mtype };

#define ME     (_pid)
#define LEFT   (ME)
#define RIGHT  ((ME + 1) % N)

active [N] proctype Phil() {
Thinking: if :: take[ME*N + LEFT]!pick  -> goto HasLeft  fi;
HasLeft:  if :: take[ME*N + RIGHT]!pick -> goto Eating   fi;
Eating:   if :: drop[ME*N + LEFT]!put   -> goto HasRight fi;
HasRight: if :: drop[ME*N + RIGHT]!put  -> goto Thinking fi
}

#define F      (_pid - N)
#define OWNER  (F)                 /* the philosopher whose left fork this is */
#define OTHER  ((F + N - 1) % N)   /* the philosopher whose right fork this is */

active [N] proctype Fork() {
Free:    if
         :: take[OWNER*N + F]?pick -> goto ByOwner
         :: take[OTHER*N + F]?pick -> goto ByOther
         fi;
ByOwner: if :: drop[OWNER*N + F]?put -> goto Free fi;
ByOther: if :: drop[OTHER*N + F]?put -> goto Free fi
}
