"""Exports of a checked system to the languages of other tools: Promela, for SPIN."""
