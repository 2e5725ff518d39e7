"""The generated controller on the host: compile it (:mod:`.library`), drive it through ctypes
(:mod:`.harness`) and close the loop (:mod:`.simulate`) with the rotor plant (:mod:`.plant`)
for a scenario (:mod:`.scenario`, sampled period by period by :mod:`.timeline`); and the C's
bit-exact integer model on the quantized tables (:mod:`.intmodel`, with its input clamps
:mod:`.intinputs`, fault detector :mod:`.intfault`, scheduler :mod:`.intsched` and recovery
:mod:`.intrecover`), which the tests run beside the C.

Used by the design report and by the C-level tests.
"""
