"""The control law of ``amb_step``: what one period computes, and every view of it.

The law of each mode is described once (:mod:`amb_codegen.law.description`) from its terms
(:mod:`.term`, :mod:`.terms`: each owns its gain block, linear block, integer arithmetic and C
fragment); the scheduler's semantics (:mod:`.scheduler`) and the closed-loop state-space
matrices and frequency response (:mod:`.statespace`) are derived from it. The bit-exact
integer model of the whole controller runs the terms' integer views on the quantized tables
(:mod:`amb_codegen.host.intmodel`, a floor up); the cost is counted from the C it renders to
(:mod:`amb_codegen.emit.cost`).
"""
