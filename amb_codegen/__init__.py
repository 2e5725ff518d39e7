"""amb-codegen: verified gain-scheduled AMB controllers emitted as fixed-point C28x firmware.

The package is a pipeline of stages, one module each::

    config -> model -> analysis -> design -> verify -> quantize -> render

Every stage is a set of pure functions between frozen dataclasses; :mod:`amb_codegen.cli`
only wires them together and writes files.
"""

__version__ = "0.1.0"
