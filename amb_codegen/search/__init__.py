"""The searches: choices that call the verification, each a stage of its own above it.

:mod:`.cutoff` chooses the derivative's cutoff (``law.derivative_cutoff_hz = 0``) and pins it
into the configuration every stage below takes; :mod:`.robust` chooses fault-mode weights that
hold the tolerance corners where the configured ones do not.
"""
