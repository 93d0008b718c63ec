"""Hypothesis profiles: `make test` is deterministic (derandomized, no example database, so a
fresh clone and every later run try the same examples); `make test-all` (ESM_HEAVY=1) explores
with fresh seeds."""
import os

from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", database=None, print_blob=True)
settings.load_profile("explore" if os.environ.get("ESM_HEAVY") else "deterministic")

# `import esm` loads its API lazily (so that the command line takes its signals first); the tests
# load it whole before any of them runs, so that a module first imported inside a test never binds
# a function that the test has monkeypatched.
import esm.api  # noqa: E402,F401
import esm.check.report  # noqa: E402,F401
import esm.check.verdicts  # noqa: E402,F401
