"""The exit codes of every `esm` command, decided in one place (documented in README.md)."""

EXIT_OK = 0
EXIT_VIOLATION = 1
EXIT_INPUT = 2
EXIT_LIMIT = 3
EXIT_INTERRUPTED = 130
EXIT_INTERNAL = 70  # EX_SOFTWARE: a bug in esm
EXIT_OUTPUT = 2  # an output cannot be written (a full disk); 1 instead if a violation was found
