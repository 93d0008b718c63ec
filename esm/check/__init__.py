"""Checking: the synchronous product of a model, its exploration by the reference and the
vectorised engines, linear-time properties under fairness, verdicts, traces and reports."""
