"""The generated controller on the host: compile it (:mod:`.library`), drive it through ctypes
(:mod:`.harness`) and close the loop (:mod:`.simulate`) with the rotor plant (:mod:`.plant`)
for a scenario (:mod:`.scenario`, sampled period by period by :mod:`.timeline`).

Used by the design report and by the C-level tests.
"""
