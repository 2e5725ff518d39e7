"""Configurations used across the tests, built as TOML text so they exercise the loader."""

from __future__ import annotations

from amb_codegen import config

#: The paper's Table I rotor, isotropic (2020, Table I; 30.500 N/m read as 30 500 N/m), with
#: exact parameters as the paper designs it (every ``[tolerance]`` 0: the nominal design, its
#: refusal and its remedies; the tolerance corners have their own tests).
TABLE_I = (
    config.default_text()
    .replace("kx = [36600.0, 30500.0]", "kx = 30500.0")
    .replace("mass = 0.1 ", "mass = 0.0 ")
    .replace("Ie = 0.1 ", "Ie = 0.0 ")
    .replace("ki = [0.1, 0.1] ", "ki = [0.0, 0.0] ")
    .replace("kx = [0.2, 0.2] ", "kx = [0.0, 0.0] ")
)

#: Length of the one-line summary of a refusal (mode, band, worst |z|): two terminal lines.
SUMMARY_CHARS_MAX = 200


def table_i(**replace: str) -> config.Config:
    """Table I rotor with ``old=new`` textual replacements applied (keys are ignored)."""
    text = TABLE_I
    for pair in replace.values():
        old, new = pair.split("=>")
        assert old in text, old
        text = text.replace(old, new)
    return config.parse(text, "table_i.toml")


def from_text(text: str, name: str = "test.toml") -> config.Config:
    """Parse a configuration text."""
    return config.parse(text, name)
