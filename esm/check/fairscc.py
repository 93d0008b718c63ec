"""Compiled kernels (numba) for the fair-cycle search of esm/check/vliveness.py.

The product of the state graph with a Büchi automaton is never stored: product node s·K + q is
(graph state s, automaton state q), and its successors are made when asked, from the graph's
compressed rows (`off`, `tgt`, `mv`) and the automaton's (`aoff`, `adst`), keeping those whose
automaton state's literals hold (`fits[r, t]`, or a region other than NO_NODE). A state without
steps stutters (move −1).

`search` is a path-based depth-first search for strongly connected components (Gabow's; the
on-the-fly emptiness check of Couvreur, 1999): each open component on the roots stack carries
what its nodes and internal edges gather — the acceptance sets met, the fairness units moved,
the units enabled somewhere and those not enabled somewhere — so a fair accepting cycle is
reported as soon as the part of a component found so far holds one: a strongly connected set of
nodes has a cycle through all its nodes and edges. A completed component whose only fault is a
strongly fair unit enabled in it and never moved is handed back (status REFINE) with the nodes
that do not enable such a unit, to be searched again as a region of its own (Emerson–Lei).

The search runs in slices of `budget` edge visits and resumes where it stopped, so that Ctrl-C
and progress reach Python between slices. Unit sets are bitsets of W 64-bit words."""
from __future__ import annotations

import numpy as np

from .jit import njit

# registers of a search (an int64 array kept between slices)
DTOP, NTOP, RTOP, COUNTER, RID, NEXT_ROOT, STATUS, FROM, TO = range(9)
REGISTERS = 9
RUNNING, FOUND, DONE, REFINE = 0, 1, 2, 3
LEFT = -1  # the region of a node whose component is judged (no fair cycle through it)
NO_NODE = -3  # the region of a number that is no node (its automaton state cannot read its state)


@njit(nogil=True)
def enabled_units(off, mv, mb, en):
    """en[s] = the units some step from state s is a move of (OR of mb[move + 1])."""
    for s in range(len(off) - 1):
        for e in range(off[s], off[s + 1]):
            for w in range(en.shape[1]):
                en[s, w] |= mb[mv[e] + 1, w]


@njit(nogil=True, inline="always")  # called at every merge: a call costs more
def _weakly_fair_accepting(j, r_cyc, r_acc, full, r_moved, r_notall, weak):
    """Whether open component j has a cycle through every acceptance set on which every weakly
    fair unit moves or is somewhere not enabled."""
    if not r_cyc[j] or (r_acc[j] & full) != full:
        return False
    for w in range(weak.shape[0]):
        if weak[w] & ~(r_notall[j, w] | r_moved[j, w]):
            return False
    return True


@njit(nogil=True, inline="always")
def _starves(j, r_moved, r_any, strong):
    """Whether open component j enables a strongly fair unit somewhere and never moves it."""
    for w in range(strong.shape[0]):
        if strong[w] & r_any[j, w] & ~r_moved[j, w]:
            return True
    return False


@njit(nogil=True)
def search(reg, roots, off, tgt, mv, K, aoff, adst, acc, full, en, mb, weak, strong,
           node_info, dfs_node, dfs_s, dfs_e, dfs_a, stack, r_pos, r_move, r_acc, r_cyc, r_moved,
           r_any, r_notall, budget):
    """Resume the search of region reg[RID] from `roots` for at most `budget` edge visits; sets
    reg[STATUS]: RUNNING (budget spent), FOUND (stack[FROM:TO] is a strongly connected set
    holding a fair accepting cycle), DONE (none in the region), REFINE (stack[FROM:TO] are the
    nodes of a starved component left after the cut: the caller gives them a region of their
    own and resumes). node_info[m] is node m's region (NO_NODE where its automaton state's
    literals do not hold) and preorder number side by side: one cache line for both, read at
    random for every edge. A frame of the depth-first stack is a node, its graph state, and where
    its next successor is looked for (its graph edge, its automaton successor): no division in
    the inner loop."""
    W = weak.shape[0]
    rid = reg[RID]
    dtop, ntop, rtop, counter = reg[DTOP], reg[NTOP], reg[RTOP], reg[COUNTER]
    if reg[STATUS] == REFINE:  # the caller took the kept nodes: the component is closed
        ntop = reg[FROM]
        reg[STATUS] = RUNNING
    steps = 0
    status = RUNNING
    while steps < budget:
        if dtop == 0:  # the next root not yet searched
            i = reg[NEXT_ROOT]
            while i < len(roots) and (node_info[roots[i], 1] != -1 or node_info[roots[i], 0] != rid):
                i += 1
            reg[NEXT_ROOT] = i + 1
            if i >= len(roots):
                status = DONE
                break
            m, move = roots[i], -1
            sm = m // K
        else:
            n = dfs_node[dtop - 1]
            s = dfs_s[dtop - 1]
            q = n - s * K
            lo, hi = off[s], off[s + 1]
            stutter = lo == hi
            if stutter:
                hi = lo + 1
            a_end = aoff[q + 1]
            e, a = dfs_e[dtop - 1], dfs_a[dtop - 1]
            m, move = -1, -1
            while e < hi:
                t = s if stutter else np.int64(tgt[e])
                while a < a_end:
                    x = t * K + adst[a]
                    a += 1
                    steps += 1
                    if node_info[x, 0] == rid:
                        m = x
                        break
                if m >= 0:
                    move = -1 if stutter else np.int64(mv[e])
                    sm = t
                    break
                e += 1
                a = aoff[q]
            dfs_e[dtop - 1], dfs_a[dtop - 1] = e, a  # where the next look at n's steps begins
            if m < 0:  # n is done: close its component if it is the root
                dtop -= 1
                j = rtop - 1
                if stack[r_pos[j]] != n:
                    continue
                rtop -= 1
                pos = r_pos[j]
                # fair but for strong starvation: cut the nodes that enable a starved unit
                starved = (_weakly_fair_accepting(j, r_cyc, r_acc, full, r_moved, r_notall, weak)
                           and _starves(j, r_moved, r_any, strong))
                kept = pos
                for x in range(pos, ntop):
                    node = stack[x]
                    keep = starved
                    if starved:
                        for w in range(W):
                            if en[node // K, w] & strong[w] & r_any[j, w] & ~r_moved[j, w]:
                                keep = False
                    if keep:
                        stack[kept] = node
                        kept += 1
                    else:
                        node_info[node, 0] = LEFT
                if kept > pos:
                    reg[FROM], reg[TO] = pos, kept
                    status = REFINE
                    break
                ntop = pos
                continue
            if node_info[m, 1] != -1:  # on the stack (a judged node has left the region): merge
                im = node_info[m, 1]
                while node_info[stack[r_pos[rtop - 1]], 1] > im:
                    j = rtop - 1
                    r_acc[j - 1] |= r_acc[j]
                    for w in range(W):
                        r_moved[j - 1, w] |= r_moved[j, w] | mb[r_move[j] + 1, w]
                        r_any[j - 1, w] |= r_any[j, w]
                        r_notall[j - 1, w] |= r_notall[j, w]
                    rtop -= 1
                j = rtop - 1
                r_cyc[j] = True
                for w in range(W):
                    r_moved[j, w] |= mb[move + 1, w]
                if (_weakly_fair_accepting(j, r_cyc, r_acc, full, r_moved, r_notall, weak)
                        and not _starves(j, r_moved, r_any, strong)):
                    reg[FROM], reg[TO] = r_pos[j], ntop
                    status = FOUND
                    break
                continue
        # push m, reached by `move` (−1 for a root: no move)
        node_info[m, 1] = counter
        counter += 1
        dfs_node[dtop] = m
        dfs_s[dtop] = sm
        dfs_e[dtop] = off[sm]
        dfs_a[dtop] = aoff[m - sm * K]
        dtop += 1
        stack[ntop] = m
        r_pos[rtop] = ntop
        ntop += 1
        r_move[rtop] = move
        r_acc[rtop] = acc[m - sm * K]
        r_cyc[rtop] = False
        for w in range(W):
            r_moved[rtop, w] = 0
            r_any[rtop, w] = en[sm, w]
            r_notall[rtop, w] = ~en[sm, w]
        rtop += 1
    reg[DTOP], reg[NTOP], reg[RTOP], reg[COUNTER] = dtop, ntop, rtop, counter
    reg[STATUS] = status


@njit(nogil=True)
def shortest_prefix(starts, goal, off, tgt, fits, aoff, adst, parent, queue):
    """A breadth-first search of the product from `starts` to the nearest node with goal[node];
    parent[node] (all −2 on entry) is filled on the way, −1 at the starts. Returns the node
    reached, or −1."""
    K = fits.shape[0]
    head, tail = 0, 0
    for x in starts:
        if parent[x] == -2:
            parent[x] = -1
            queue[tail] = x
            tail += 1
    while head < tail:
        n = queue[head]
        head += 1
        if goal[n]:
            return n
        s, q = n // K, n % K
        lo, hi = off[s], off[s + 1]
        for k in range(max(hi - lo, 1)):
            t = s
            if lo < hi:
                t = np.int64(tgt[lo + k])
            for a in range(aoff[q], aoff[q + 1]):
                r = adst[a]
                m = t * K + r
                if fits[r, t] and parent[m] == -2:
                    parent[m] = n
                    queue[tail] = m
                    tail += 1
    return -1


@njit(nogil=True)
def inner_edges(nodes, inside, off, tgt, mv, fits, aoff, adst):
    """The product edges between `nodes` (sorted; inside[node] marks them), as positions in
    `nodes`, sources increasing, with their moves (−1: stuttering)."""
    K = fits.shape[0]
    src, dst, mov = [], [], []
    for i in range(len(nodes)):
        n = nodes[i]
        s, q = n // K, n % K
        lo, hi = off[s], off[s + 1]
        for k in range(max(hi - lo, 1)):
            t, mo = s, np.int64(-1)
            if lo < hi:
                t, mo = np.int64(tgt[lo + k]), np.int64(mv[lo + k])
            for a in range(aoff[q], aoff[q + 1]):
                r = adst[a]
                m = t * K + r
                if fits[r, t] and inside[m]:
                    src.append(i)
                    dst.append(np.searchsorted(nodes, m))
                    mov.append(mo)
    return np.array(src, dtype=np.int64), np.array(dst, dtype=np.int64), np.array(mov, dtype=np.int64)
