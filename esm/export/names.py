"""Promela identifiers for esm names, for every exporter of esm/export.

An esm name becomes a Promela identifier that SPIN parses and that the C compiler accepts in the
pan.c SPIN writes from it: globals become fields of pan's state (`now.NAME`), locals fields of a
process's struct, a proctype `NAME` defines a macro `PNAME`, and the headers pan.c includes
define hundreds of macros (`EOF`, `NULL`, `errno`, `unix`, ...) that would replace a field's
name. `PromelaNames` gives one identifier per esm name (per scope), so that

- a name that is safe is kept as it is (`CONTROLADOR`, `x_E`);
- a name that SPIN, C or pan reserves gets the prefix `e_` (`char` → `e_char`, `_p` → `e_p`);
- any other character becomes `_` (`Leg[3]` → `Leg_3`), a letter with an accent loses it
  (`pêndulo` → `pendulo`), and one with no ASCII form its code (`cα` → `c_u3b1`);
- a name that is taken already gets a number (`x` taken: `x_2`);
- locals (a process's variables and labels) avoid every global name (a local named like a
  proctype is a syntax error in a remote reference `P:x`) and the names of their own scope;
  locals of two processes may share a name.

Names are kept as they are only if no other name of the file translates onto them, whatever the
order they are asked for: an exporter tells the names it will ask for first (`expect`), and the
translations avoid every safe name expected. The result is deterministic: the same system gives
the same file. An exporter uses it as

    names = PromelaNames()
    names.expect(["Leg[3]", "c"])                  # the global names it will ask for
    names.expect(["x", "in_Up"], scope="Leg[3]")   # and each process's
    proc = names.proctype("Leg[3]")                # Leg_3 (and pan's macro PLeg_3 reserved)
    x = names.get("variable", "x", "Leg[3]")       # a local of that process
"""
from __future__ import annotations

import re
import unicodedata
from typing import Iterable

__all__ = ["PromelaNames", "RESERVED", "is_reserved"]

# Promela's keywords and predefined names (SPIN 6.5), and the operators of its `ltl` formulas.
PROMELA_WORDS = frozenset("""
    active assert atomic bit bool break byte c_code c_decl c_expr c_state c_track chan D_proctype
    d_step do else empty enabled eval false fi for full get_priority goto hidden if in init inline
    int len local ltl mtype nempty never nfull notrace np_ od of pc_value pid printf printm
    priority proctype provided return run select set_priority short show skip timeout trace true
    typedef unless unsigned xr xs STDIN
    always eventually until weakuntil stronguntil release next implies equivalent U V W X
""".split())

# C's keywords (C89 to C11) and GNU C's, which pan.c is compiled as.
C_KEYWORDS = frozenset("""
    auto break case char const continue default do double else enum extern float for goto if
    inline int long register restrict return short signed sizeof static struct switch typedef
    union unsigned void volatile while asm typeof alignas alignof bool noreturn static_assert
    thread_local
""".split())

# The object-like macros defined where pan.c's code is compiled (SPIN 6.5.2's pan.h and the C
# headers pan.c includes, on Debian, under the compile options of pan's manual: -DNOREDUCE,
# -DNOCLAIM, -DNFAIR, -DBFS, -DCOLLAPSE, -DBITSTATE, -DSAFETY, -DNP, -DHC4, -DMA, -DMEMLIM,
# -DVERBOSE): every name `gcc -E -dM pan.c` lists that does not begin with `_` (those are all
# renamed). A field named as one of them is replaced by its value. tests/test_spin_names.py
# checks the list against the compiler of the machine that runs it.
PAN_MACROS = frozenset("""
    ACCEPT_LAB ACCESSPERMS AIO_PRIO_DELTA_MAX ALLPERMS ALL_P ALPHA_F ASYNC AT_EACCESS AT_FDCWD
    AT_REMOVEDIR AT_SYMLINK_FOLLOW AT_SYMLINK_NOFOLLOW AUTO_RESIZE A_V BACKWARD_MOVES BAD BASE
    BC_BASE_MAX BC_DIM_MAX BC_SCALE_MAX BC_STRING_MAX BFS BFS_GEN BFS_GLOB BFS_ID BFS_INQ BFS_MASK
    BFS_MAXLOCKS BFS_MAXPROCS BFS_MEM BFS_ORD BFS_PAR BFS_PRINT BFS_RESERVE BFS_STAGGER BFS_STATE
    BFS_W BIG_ENDIAN BITSTATE BUFSIZ BUS_ADRALN BUS_ADRERR BUS_MCEERR_AO BUS_MCEERR_AR BUS_OBJERR
    BYTE_ORDER CHARCLASS_NAME_MAX CHAR_BIT CHAR_MAX CHAR_MIN CHECK CHUNK CLD_CONTINUED CLD_DUMPED
    CLD_EXITED CLD_KILLED CLD_STOPPED CLD_TRAPPED CLOCKS_PER_SEC CLOCK_BOOTTIME CLOCK_BOOTTIME_ALARM
    CLOCK_MONOTONIC CLOCK_MONOTONIC_COARSE CLOCK_MONOTONIC_RAW CLOCK_PROCESS_CPUTIME_ID
    CLOCK_REALTIME CLOCK_REALTIME_ALARM CLOCK_REALTIME_COARSE CLOCK_TAI CLOCK_THREAD_CPUTIME_ID
    CNT_P COLLAPSE COLL_WEIGHTS_MAX CONTINUE DEBUG DEFFILEMODE DELAYTIMER_MAX DELTA E2BIG EACCES
    EADDRINUSE EADDRNOTAVAIL EADV EAFNOSUPPORT EAGAIN EALREADY EBADE EBADF EBADFD EBADMSG EBADR
    EBADRQC EBADSLT EBFONT EBUSY ECANCELED ECHILD ECHRNG ECOMM ECONNABORTED ECONNREFUSED ECONNRESET
    EDEADLK EDEADLOCK EDESTADDRREQ EDOM EDOTDOT EDQUOT EEXIST EFAULT EFBIG EHOSTDOWN EHOSTUNREACH
    EHWPOISON EIDRM EILSEQ EINPROGRESS EINTR EINVAL EIO EISCONN EISDIR EISNAM EKEYEXPIRED
    EKEYREJECTED EKEYREVOKED EL2HLT EL2NSYNC EL3HLT EL3RST ELIBACC ELIBBAD ELIBEXEC ELIBMAX ELIBSCN
    ELNRNG ELOOP EMEDIUMTYPE EMFILE EMLINK EMSGSIZE EMULTIHOP ENAMETOOLONG ENAVAIL ENETDOWN
    ENETRESET ENETUNREACH ENFILE ENOANO ENOBUFS ENOCSI ENODATA ENODEV ENOENT ENOEXEC ENOKEY ENOLCK
    ENOLINK ENOMEDIUM ENOMEM ENOMSG ENONET ENOPKG ENOPROTOOPT ENOSPC ENOSR ENOSTR ENOSYS ENOTBLK
    ENOTCONN ENOTDIR ENOTEMPTY ENOTNAM ENOTRECOVERABLE ENOTSOCK ENOTSUP ENOTTY ENOTUNIQ ENXIO EOF
    EOPNOTSUPP EOVERFLOW EOWNERDEAD EPERM EPFNOSUPPORT EPIPE EPROTO EPROTONOSUPPORT EPROTOTYPE
    ERANGE EREMCHG EREMOTE EREMOTEIO ERESTART ERFKILL EROFS ESHUTDOWN ESOCKTNOSUPPORT ESPIPE ESRCH
    ESRMNT ESTALE ESTRPIPE ETIME ETIMEDOUT ETOOMANYREFS ETXTBSY EUCLEAN EUNATCH EUSERS EWOULDBLOCK
    EXDEV EXFULL EXIT_FAILURE EXIT_SUCCESS EXPR_NEST_MAX FAPPEND FASYNC FD_CLOEXEC FD_SETSIZE FFSYNC
    FILENAME_MAX FNDELAY FNONBLOCK FOPEN_MAX FORWARD_MOVES FPE_CONDTRAP FPE_FLTDIV FPE_FLTINV
    FPE_FLTOVF FPE_FLTRES FPE_FLTSUB FPE_FLTUND FPE_FLTUNK FPE_INTDIV FPE_INTOVF FP_XSTATE_MAGIC1
    FP_XSTATE_MAGIC2 FP_XSTATE_MAGIC2_SIZE FREQ FROM_P FULLSTACK F_DUPFD F_DUPFD_CLOEXEC F_EXLCK
    F_GETFD F_GETFL F_GETLK F_GETLK64 F_GETOWN F_LOCK F_OK F_RDLCK F_SETFD F_SETFL F_SETLK F_SETLK64
    F_SETLKW F_SETLKW64 F_SETOWN F_SHLCK F_TEST F_TLOCK F_ULOCK F_UNLCK F_WRLCK GLOBAL G_int G_long
    HAS_CODE HAS_HIDDEN HAS_LTL HAS_NP HAS_TRACK HC HC4 HOST_NAME_MAX ILL_BADIADDR ILL_BADSTK
    ILL_COPROC ILL_ILLADR ILL_ILLOPC ILL_ILLOPN ILL_ILLTRP ILL_PRVOPC ILL_PRVREG INI_P INLINE_REV
    INT16_MAX INT16_MIN INT32_MAX INT32_MIN INT64_MAX INT64_MIN INT8_MAX INT8_MIN INTMAX_MAX
    INTMAX_MIN INTPTR_MAX INTPTR_MIN INT_FAST16_MAX INT_FAST16_MIN INT_FAST32_MAX INT_FAST32_MIN
    INT_FAST64_MAX INT_FAST64_MIN INT_FAST8_MAX INT_FAST8_MIN INT_LEAST16_MAX INT_LEAST16_MIN
    INT_LEAST32_MAX INT_LEAST32_MIN INT_LEAST64_MAX INT_LEAST64_MIN INT_LEAST8_MAX INT_LEAST8_MIN
    INT_MAX INT_MIN IPC_CREAT IPC_EXCL IPC_NOWAIT IPC_PRIVATE IPC_RMID IPC_SET IPC_STAT IfNotBlocked
    LINE_MAX LITTLE_ENDIAN LLONG_MAX LLONG_MIN LOCAL LOCK_EX LOCK_NB LOCK_SH LOCK_UN LOGIN_NAME_MAX
    LONG_MAX LONG_MIN L_BOUND L_INCR L_SET L_XTND L_ctermid L_tmpnam MA MAXPROC MAXQ MAX_CANON
    MAX_INPUT MB_CUR_MAX MB_LEN_MAX MEMLIM MINSIGSTKSZ MORE_P MQ_PRIO_MAX NAME_MAX NCLAIMS NCORE
    NDONE_P NFAIR NFDBITS NGREG NGROUPS_MAX NOCLAIM NOCOMP NOFAIR NOREDUCE NP NQS NRUNS NSIG NTRANS
    NULL ONE_L O_ACCMODE O_APPEND O_ASYNC O_CLOEXEC O_CREAT O_DIRECTORY O_DSYNC O_EXCL O_FSYNC
    O_NDELAY O_NOCTTY O_NOFOLLOW O_NONBLOCK O_RDONLY O_RDWR O_RSYNC O_SYNC O_TRUNC O_WRONLY PAN_H
    PATH_MAX PDP_ENDIAN PIPE_BUF POLL_ERR POLL_HUP POLL_IN POLL_MSG POLL_OUT POLL_PRI
    POSIX_FADV_DONTNEED POSIX_FADV_NOREUSE POSIX_FADV_NORMAL POSIX_FADV_RANDOM POSIX_FADV_SEQUENTIAL
    POSIX_FADV_WILLNEED PROG_LAB PTHREAD_DESTRUCTOR_ITERATIONS PTHREAD_KEYS_MAX PTHREAD_STACK_MIN
    PTRDIFF_MAX PTRDIFF_MIN PUTPID P_tmpdir PanSource Pclaim Q_EMPT_F Q_EMPT_T Q_FULL_F Q_FULL_T
    Q_PROVISO RAND_MAX REACH REM_REFS REM_VARS RE_DUP_MAX RTSIG_MAX R_OK SAFETY SA_INTERRUPT
    SA_NOCLDSTOP SA_NOCLDWAIT SA_NODEFER SA_NOMASK SA_ONESHOT SA_ONSTACK SA_RESETHAND SA_RESTART
    SA_SIGINFO SA_STACK SCHAR_MAX SCHAR_MIN SEEK_CUR SEEK_END SEEK_SET SEGV_ACCADI SEGV_ACCERR
    SEGV_ADIDERR SEGV_ADIPERR SEGV_BNDERR SEGV_MAPERR SEGV_MTEAERR SEGV_MTESERR SEGV_PKUERR
    SEM_VALUE_MAX SFH SHMLBA SHM_DEST SHM_EXEC SHM_HUGETLB SHM_INFO SHM_LOCK SHM_LOCKED
    SHM_NORESERVE SHM_R SHM_RDONLY SHM_REMAP SHM_RND SHM_STAT SHM_STAT_ANY SHM_UNLOCK SHM_W SHRT_MAX
    SHRT_MIN SIGABRT SIGALRM SIGBUS SIGCHLD SIGCLD SIGCONT SIGEV_NONE SIGEV_SIGNAL SIGEV_THREAD
    SIGEV_THREAD_ID SIGFPE SIGHUP SIGILL SIGINT SIGIO SIGIOT SIGKILL SIGPIPE SIGPOLL SIGPROF SIGPWR
    SIGQUIT SIGRTMAX SIGRTMIN SIGSEGV SIGSTKFLT SIGSTKSZ SIGSTOP SIGSYS SIGTERM SIGTRAP SIGTSTP
    SIGTTIN SIGTTOU SIGURG SIGUSR1 SIGUSR2 SIGVTALRM SIGWINCH SIGXCPU SIGXFSZ SIG_ATOMIC_MAX
    SIG_ATOMIC_MIN SIG_BLOCK SIG_DFL SIG_ERR SIG_IGN SIG_SETMASK SIG_UNBLOCK SIZE_MAX SI_ASYNCIO
    SI_ASYNCNL SI_DETHREAD SI_KERNEL SI_MESGQ SI_QUEUE SI_SIGIO SI_TIMER SI_TKILL SI_USER SSIZE_MAX
    SS_DISABLE SS_ONSTACK STDERR_FILENO STDIN_FILENO STDOUT_FILENO SYNC S_A S_BLKSIZE S_IEXEC
    S_IFBLK S_IFCHR S_IFDIR S_IFIFO S_IFLNK S_IFMT S_IFREG S_IFSOCK S_IREAD S_IRGRP S_IROTH S_IRUSR
    S_IRWXG S_IRWXO S_IRWXU S_ISGID S_ISUID S_ISVTX S_IWGRP S_IWOTH S_IWRITE S_IWUSR S_IXGRP S_IXOTH
    S_IXUSR SpinVersion StackSize TIMEOUT_F TIMER_ABSTIME TIME_UTC TMP_MAX TRANSITIONS TTY_NAME_MAX
    TWIDTH T_FREE T_HC T_ID T_ROW T_ROW_MASK T_ROW_SIZE T_STAT T_VSZ UCHAR_MAX UINT16_MAX UINT32_MAX
    UINT64_MAX UINT8_MAX UINTMAX_MAX UINTPTR_MAX UINT_FAST16_MAX UINT_FAST32_MAX UINT_FAST64_MAX
    UINT_FAST8_MAX UINT_LEAST16_MAX UINT_LEAST32_MAX UINT_LEAST64_MAX UINT_LEAST8_MAX UINT_MAX
    ULLONG_MAX ULONG_MAX UPTO_P USE_TDH USHRT_MAX UTIME_NOW UTIME_OMIT UnBlock VECTORSZ VERBOSE VERI
    V_A V_PROVISO WAIT_MAX WCHAR_MAX WCHAR_MIN WCONTINUED WEXITED WINT_MAX WINT_MIN WNOHANG WNOWAIT
    WS WSTOPPED WUNTRACED W_OK XATTR_LIST_MAX XATTR_NAME_MAX XATTR_SIZE_MAX XUSAFE X_OK errno linux
    sa_handler sa_sigaction si_addr si_addr_lsb si_arch si_band si_call_addr si_fd si_int si_lower
    si_overrun si_pid si_pkey si_ptr si_status si_stime si_syscall si_timerid si_uid si_upper
    si_utime si_value sigev_notify_attributes sigev_notify_function st_atime st_ctime st_mtime
    static_assert stderr stdin stdout uchar uint ulong unix ushort wasnew
    i386
""".split())

RESERVED = PROMELA_WORDS | C_KEYWORDS | PAN_MACROS
# Macros pan.h numbers per process or queue (`Air0`, `maxseq1`, ...) and its struct types.
_NUMBERED = re.compile(r"(Air|maxseq|minseq|CONTINUE|HC|B_PHASE|P|Q)\d+")
_SAFE = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def is_reserved(name: str) -> bool:
    """Whether SPIN, pan.c or the C compiler gives `name` a meaning of its own."""
    return name in RESERVED or name.startswith("_") or _NUMBERED.fullmatch(name) is not None


def _ascii(name: str) -> str:
    """`name` in letters, digits and single `_`: an accent dropped, any other letter its code."""
    parts = []
    for c in unicodedata.normalize("NFKD", name):
        if unicodedata.combining(c):
            continue
        parts.append(c if c.isascii() and (c.isalnum() or c == "_") else
                     f"_u{ord(c):x}_" if c.isalnum() else "_")
    return re.sub(r"__+", "_", "".join(parts)).strip("_")


class PromelaNames:
    """The identifiers of one Promela file: `get` gives each (scope, kind, esm name) its own."""

    def __init__(self) -> None:
        self.given: dict[tuple[str | None, str, str], str] = {}
        self.globals: set[str] = set()  # identifiers given in the global scope
        self.scopes: dict[str, set[str]] = {}  # identifiers given per local scope
        self.locals: set[str] = set()  # identifiers given in any local scope
        self.kept_global: set[str] = set()  # safe names expected in the global scope
        self.kept: dict[str, set[str]] = {}  # safe names expected per local scope
        self.kept_locals: set[str] = set()  # safe names expected in any local scope
        self.proctypes: set[str] = set()  # `P` + each proctype's identifier: macros of pan.h

    def expect(self, names: Iterable[str], scope: str | None = None) -> None:
        """Names that will be asked for in `scope` (None: global): the safe ones stay as they
        are, whichever is asked for first."""
        kept = self.kept_global if scope is None else self.kept.setdefault(scope, set())
        safe = [n for n in names if self._safe(n)]
        kept.update(safe)
        if scope is not None:
            self.kept_locals.update(safe)

    def get(self, kind: str, name: str, scope: str | None = None) -> str:
        """The identifier of `name` (of `kind`: machine, variable, label, ...) in `scope`: the
        same each time it is asked for, and no other name's."""
        key = (scope, kind, name)
        if key not in self.given:
            ident = self._choose(name, scope, proctype=kind == "proctype")
            self.given[key] = ident
            if scope is None:
                self.globals.add(ident)
            else:
                self.scopes.setdefault(scope, set()).add(ident)
                self.locals.add(ident)
        return self.given[key]

    def proctype(self, name: str) -> str:
        """A proctype's identifier (global): pan.h then defines the macro `P` + it, which no
        other name may be."""
        ident = self.get("proctype", name, None)
        self.proctypes.add("P" + ident)
        return ident

    def _safe(self, name: str) -> bool:
        return _SAFE.fullmatch(name) is not None and not is_reserved(name)

    def _free(self, ident: str, scope: str | None, expected_too: bool) -> bool:
        """Whether `ident` can name something new in `scope`; `expected_too`: not even a safe
        name expected there (which only that name may take)."""
        if is_reserved(ident) or ident in self.proctypes or ident in self.globals:
            return False
        if expected_too and ident in self.kept_global:
            return False
        if scope is None:
            return ident not in self.locals and not (expected_too and ident in self.kept_locals)
        return ident not in self.scopes.get(scope, ()) and not (
            expected_too and ident in self.kept.get(scope, ()))

    def _choose(self, name: str, scope: str | None, proctype: bool = False) -> str:
        def free(ident: str, expected_too: bool) -> bool:
            return self._free(ident, scope, expected_too) and not (
                proctype and ("P" + ident in self.globals or "P" + ident in self.locals))

        if self._safe(name) and free(name, expected_too=False) and (
                scope is None or name not in self.kept_global):
            return name
        base = _ascii(name)
        if not base or not base[0].isalpha() or is_reserved(name) or is_reserved(base):
            base = "e_" + base if base else "e"
        candidate, n = base, 1
        while not free(candidate, expected_too=True):
            n += 1
            candidate = f"{base}_{n}"
        return candidate
