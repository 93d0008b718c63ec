"""The limits of the language front end, in one place (docs/language.md lists each).

Each keeps a small file from taking minutes or gigabytes before it is refused, is checked before
the work it bounds, and lies far above what a model written by hand (or by a script) needs: the
largest spec of specs/ has under 500 tokens, 7 machines and quantifiers over 6 members."""
from __future__ import annotations

MAX_TOKENS = 200_000  # words, numbers and symbols of a file (comments and layout do not count)
MAX_NESTING = 200  # brackets, and operators, nested in one another: the tree walkers recurse
MAX_CONST_BITS = 256  # a constant value (literal, `const`, a folded subexpression) lies within ±2^256
MAX_CONST = 2**MAX_CONST_BITS
MAX_VALUE_BITS = 4096  # bits an expression's values may need, counting each variable as 63 bits
MAX_INT = 2**62  # bounds of integer types, so that packed states fit numpy's int64
MAX_EXPANSION = 10_000  # members of a range that a family, a `for` or a quantifier may expand to
MAX_FAMILY = 1024  # members of one family of machines
MAX_MACHINES = 4096  # machine instances of a whole file, summed over its families
MAX_ACTIONS = 100_000  # basic actions of a whole file once families and `for` loops are expanded
MAX_NAMES = 500_000  # indexed names (`c[0..9]`) a whole file may expand to, summed over its families
MAX_QUANTIFIED = 100_000  # instances of quantified bodies in a file (nested quantifiers multiply)
