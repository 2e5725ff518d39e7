"""Admission of a configuration: its keys (:mod:`amb_codegen.config`), then the checks across
keys and against the target (:mod:`.rules`, a dry run of the quantizer's own computations:
board periods, declared limits, the detector, table memory), before anything is designed.

Every command loads its configuration through :func:`load` / :func:`parse`, so each refuses
what ``build`` would refuse with a :class:`~amb_codegen.errors.ConfigError` naming the key.
:func:`default_text` is ``amb-codegen init``'s file: the embedded default with every key's
range, the rules' conditions included; :mod:`.reference` the README's table of keys.
"""

from __future__ import annotations

from amb_codegen.admit.load import default_text, load, parse
from amb_codegen.admit.rules import RULES, Rule, accepts, check, conditions

__all__ = ["RULES", "Rule", "accepts", "check", "conditions", "default_text", "load", "parse"]
