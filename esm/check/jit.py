"""numba's `njit` with a machine-code cache that mends itself.

numba keeps each compiled function in an index (`.nbi`) and data files (`.nbc`) beside its
module. A file cut short (a full disk, a killed process, a copy that stopped) made numba raise
UnpicklingError on every later call, so every large check failed until the user found and
deleted the files. Here a cache entry that cannot be read counts as missing, as the parser's
damaged cache does (esm/lang/parse.py): the function is compiled again and its files are
rewritten, healthy. One note on stderr says so, once per run."""
from __future__ import annotations

import sys
from typing import Callable

from numba import njit as _numba_njit
from numba.core.caching import FunctionCache, IndexDataCacheFile

_noted: list[str] = []


def _note_damaged(path: str) -> None:
    if _noted:
        return
    _noted.append(path)
    try:
        print(f"esm: note: the compiled-code cache {path} was damaged; compiling again "
              "(a few seconds, once)", file=sys.stderr)
    except OSError:  # stderr gone: the note is not worth a failure
        pass


class _MendingIndex(IndexDataCacheFile):
    """An index that cannot be read is an empty one; the next save writes it anew."""

    def _load_index(self) -> dict:
        try:
            return super()._load_index()
        except Exception:  # truncated, garbage, an unknown class: any way a pickle fails
            _note_damaged(self._index_path)
            return {}


class _MendingCache(FunctionCache):
    """numba's per-function cache, whose damaged entries are compiled again and overwritten."""

    def __init__(self, py_func) -> None:
        super().__init__(py_func)
        self._cache_file = _MendingIndex(cache_path=self._cache_path,
                                         filename_base=self._impl.filename_base,
                                         source_stamp=self._impl.locator.get_source_stamp())

    def _load_overload(self, sig, target_context):
        try:
            return super()._load_overload(sig, target_context)
        except Exception:  # a data file cut short or rewritten: compile; the save replaces it
            _note_damaged(f"{self._cache_path}/{self._impl.filename_base}.*.nbc")
            return None


def njit(**options) -> Callable:
    """`numba.njit(cache=True, **options)`, with the mending cache."""
    def compile_cached(function: Callable):
        dispatcher = _numba_njit(**options)(function)
        dispatcher._cache = _MendingCache(dispatcher.py_func)  # what cache=True would set
        return dispatcher
    return compile_cached
