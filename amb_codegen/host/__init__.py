"""The generated controller on the host: compile it (:mod:`.library`), drive it through ctypes
(:mod:`.harness`) and close the loop with the rotor plant (:mod:`.simulate`).

Used by the design report and by the C-level tests.
"""
