"""Hypothesis profiles: `make test` is deterministic (derandomized, no example database, so a
fresh clone and every later run try the same examples); `make test-all` (ESM_HEAVY=1) explores
with fresh seeds."""
import os

from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, database=None, print_blob=True)
settings.register_profile("explore", database=None, print_blob=True)
settings.load_profile("explore" if os.environ.get("ESM_HEAVY") else "deterministic")
