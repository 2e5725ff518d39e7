"""Emit stage: the quantized controller rendered into the output folder's files.

:mod:`.render` (Jinja environment, template context, ``manifest.json``) and :mod:`.shell` (the
hand-written F28335 firmware shell and its ``amb_board.h`` context).
"""
