"""The control law of ``amb_step``: what one period computes, and every view of it.

The law of each mode is described once (:mod:`amb_codegen.law.description`); the scheduler's
semantics (:mod:`.scheduler`), the bit-exact integer model (:mod:`.intmodel`, with its input
clamps :mod:`.intinputs`, fault detector :mod:`.intfault`, scheduler :mod:`.intsched` and
recovery :mod:`.intrecover`), the closed-loop state-space matrices and frequency response
(:mod:`.statespace`) are derived from it; its cost is counted from the C it renders to
(:mod:`amb_codegen.emit.cost`).
"""
