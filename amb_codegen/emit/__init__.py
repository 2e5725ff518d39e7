"""Emit stage: the quantized controller rendered into the output folder's files, and their cost.

:mod:`.render` (the templates' context, the Jinja environment, ``manifest.json`` by
:mod:`.manifest`), :mod:`.shell` (the hand-written F28335 firmware shell and its ``amb_board.h``
context), and the control ISR's cycles counted from the rendered C: :mod:`.cost`, on the trees
of :mod:`.cparse` (preprocessed and parsed) typed by :mod:`.csyntax`, with the memories of
:mod:`.placement` (the linker command file).
"""
