"""``amb-codegen bending``: a uniform steel shaft modelled in ROSS against the closed form.

The rotor file is written here in the format ``ross.Rotor.save`` writes (one table per
element: geometry and material; ROSS builds the elements from them when it loads the file),
so that only the command's own child process imports ROSS (7 s of CPU). ROSS's shaft elements
are Timoshenko beams (shear and rotary inertia, its defaults): the frequencies are compared
with Euler-Bernoulli's corrected to first order in (r / L)^2, the shapes and g with
Euler-Bernoulli's within that order. Without ROSS the ROSS test is skipped (failed on CI, which
installs the extra through ``make test``); the commands' errors need no ROSS.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import tomllib
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from amb_codegen.cli import main
from tests import beam
from tests.tools import on_ci

#: The shaft: the default's uniform-beam length (COMMON's L = sqrt(12 Ie / m)), 5 mm solid
#: steel as ROSS's ``materials.steel`` (rho, E, G_s), 40 elements, one bearing at node 0
#: (which the command must leave out).
LENGTH, DIAMETER, ELEMENTS = float(np.sqrt(12 * 0.0239 / 4.5)), 0.005, 40
RHO, E, G_S = 7810.0, 211e9, 81.2e9
#: The default's planes from the COG: actuators A, B, sensors A, B [m].
PLANES = (-0.099, -0.02, -0.119, 0.0024)


def _rotor_toml(version: str) -> str:
    """The shaft (and a bearing) as ``ross.Rotor.save`` writes them."""
    out = [f'ross_version = "{version}"', "", "[parameters]", ""]
    for k in range(ELEMENTS):
        tag = f"Shaft Element {k}"
        out += [
            f'["ShaftElement_{tag}"]',
            f"L = {LENGTH / ELEMENTS!r}",
            *(f"{key} = {value!r}" for key, value in
              (("idl", 0.0), ("odl", DIAMETER), ("idr", 0.0), ("odr", DIAMETER), ("n", k),
               ("axial_force", 0), ("torque", 0))),
            "shear_effects = true", "rotary_inertia = true", "gyroscopic = true",
            'shear_method_calc = "cowper"', f'tag = "{tag}"', "alpha = 0.0", "beta = 0.0", "",
            f'["ShaftElement_{tag}".material]', 'name = "Steel"', f"rho = {RHO!r}",
            f"E = {E!r}", f"G_s = {G_S!r}", "",
        ]  # fmt: skip
    zero = "[ 0,]"
    out += ['["BearingElement_Bearing 0"]', "kxx = [ 1000000.0,]", "kyy = [ 1000000.0,]"]
    out += [f"{k} = {zero}" for k in ("cxx cxy cyx cyy czz kxy kyx kzz mxx mxy myx myy mzz")
            .split()]  # fmt: skip
    out += ["n = 0", "scale_factor = 1", 'tag = "Bearing 0"', ""]
    return "\n".join(out)


def _need_ross() -> str:
    """ROSS's version, or skip (fail on CI)."""
    if importlib.util.find_spec("ross") is None:
        reason = "ROSS is not installed: pip install 'amb-codegen[ross]'"
        if on_ci():
            pytest.fail(reason + " (CI=true: make test installs it)")
        pytest.skip(reason)
    return importlib.metadata.version("ross-rotordynamics")


def _converted(tmp: Path) -> tuple[dict, str]:
    """The command's TOML for the first two modes (one child process: the whole ROSS cost)."""
    version = _need_ross()
    rotor = tmp / "shaft.toml"
    rotor.write_text(_rotor_toml(version))
    out = tmp / "bending.toml"
    res = CliRunner().invoke(main, ["bending", str(rotor), "--modes", "2", "-o", str(out)])
    assert res.exit_code == 0, res.output
    text = out.read_text()
    return tomllib.loads(text), text


def _timoshenko(mode: int) -> float:
    """Euler-Bernoulli's w with the first-order shear and rotary-inertia correction: by
    Rayleigh's quotient with the EB shape, d(w^2)/w^2 = -r^2 (int phi'^2 / int phi^2 +
    E / (kappa G) int phi'''^2 / int phi''^2), r^2 = I / A = d^2 / 16, kappa Cowper's shear
    coefficient of a solid circle 6 (1 + nu) / (7 + 6 nu), nu = E / (2 G) - 1 (ROSS's
    "cowper"). Simply supported, the bracket is k^2 (1 + E / (kappa G)): Timoshenko's."""
    nu = E / (2 * G_S) - 1
    kappa = 6 * (1 + nu) / (7 + 6 * nu)
    ints = [beam.integral(LENGTH, mode, d) for d in range(4)]
    rot, shear = ints[1] / ints[0], E / (kappa * G_S) * ints[3] / ints[2]
    area, inertia = np.pi * DIAMETER**2 / 4, np.pi * DIAMETER**4 / 64
    w_eb = beam.omega(mode, LENGTH, E * inertia, RHO * area)
    return float(w_eb * np.sqrt(1 - DIAMETER**2 / 16 * (rot + shear)))


def _frequencies(doc: dict) -> None:
    """Mode 1: ROSS's Timoshenko elements lower w by 1.05e-3 of EB's here; the first-order
    correction leaves its square, 4e-6, and the 40 elements' 1e-7: 2e-5. Mode 2 (2.8 times
    the correction, its square 3.4e-5): 1e-4. Free-free: the bearing at node 0 left out."""
    for k, tol in ((1, 2e-5), (2, 1e-4)):
        got = doc["bending"][k - 1]["frequency_hz"]
        assert got == pytest.approx(_timoshenko(k) / (2 * np.pi), rel=tol), k


def _shapes_and_g(doc: dict) -> None:
    """The shape at the four planes (normalised to the shaft's mass: the closed form's mean
    phi^2 = 1, COMMON's 1.0027, -1.1051, 1.7339, -1.2140), and g = (Ip / L) int phi'^2. The
    Timoshenko shape and rotations differ from EB's by O((r beta)^2 (1 + E / (kappa G))) =
    2.1e-3 here (measured 1.6e-3 on the shape, 2.9e-3 on g): 5e-3."""
    first = doc["bending"][0]
    mass = RHO * np.pi * DIAMETER**2 / 4 * LENGTH
    assert first["modal_mass"] == pytest.approx(mass, rel=5e-6)  # six digits written
    assert first["damping"] == 0.002  # ROSS's shaft has no damping: the default
    want = [float(beam.phi(LENGTH / 2 + p, LENGTH, 1)) for p in PLANES]
    assert [*first["actuator"], *first["sensor"]] == pytest.approx(want, abs=5e-3)
    assert want == pytest.approx([1.0027, -1.1051, 1.7339, -1.2140], abs=5e-5)
    ip = mass * DIAMETER**2 / 8
    assert first["gyroscopic"] == pytest.approx(beam.g_uniform(LENGTH, 1, ip), rel=5e-3)


def _header(text: str) -> None:
    assert f"{ELEMENTS} shaft elements, 0 disks, {ELEMENTS + 1} nodes" in text
    assert "1 bearings, 0 seals and 0 point masses left out (free-free)" in text
    assert f"z = {LENGTH / 2:.6g} m in the model" in text  # the COG: L / 2 from the left end
    # the first mode's nodes, +-0.0696 m from the COG (COMMON's uniform beam)
    (line,) = [ln for ln in text.splitlines() if ln.startswith("# bending mode 1:")]
    assert line.endswith("nodes at -0.06963, 0.06963 m from the COG")


def test_uniform_shaft_in_ross_against_the_closed_form(tmp_path: Path) -> None:
    """One test, so that the ROSS process (7-9 s of CPU) runs once however xdist spreads the
    tests over its workers."""
    doc, text = _converted(tmp_path)
    _frequencies(doc)
    _shapes_and_g(doc)
    _header(text)


def test_missing_ross_is_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A Python without ROSS: the child's import fails, the command names the extra."""
    fake = tmp_path / "site"
    fake.mkdir()
    (fake / "ross.py").write_text("raise ModuleNotFoundError(\"No module named 'ross'\")\n")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(fake), os.environ.get("PYTHONPATH", "")]))
    rotor = tmp_path / "r.toml"
    rotor.write_text("")
    out = tmp_path / "b.toml"
    res = CliRunner().invoke(main, ["bending", str(rotor), "-o", str(out)])
    assert res.exit_code == 2
    assert res.stderr == (
        "error: ROSS is not installed; install the extra: pip install 'amb-codegen[ross]'\n"
    )
    assert not out.exists()


def test_bad_rotor_files(tmp_path: Path) -> None:
    runner = CliRunner()
    res = runner.invoke(main, ["bending", str(tmp_path / "nope.toml")])
    assert res.exit_code == 2 and res.stderr == f"error: {tmp_path / 'nope.toml'}: no such file\n"
    other = tmp_path / "rotor.txt"
    other.write_text("")
    res = runner.invoke(main, ["bending", str(other)])
    assert res.exit_code == 2 and "not a ROSS rotor file" in res.stderr
    # the output is checked before ROSS runs: nothing written, no ROSS process
    res = runner.invoke(main, ["bending", str(other), "-o", str(tmp_path / "no" / "b.toml")])
    assert res.exit_code == 2 and "does not exist; nothing written" in res.stderr
    cfg = tmp_path / "my.toml"
    cfg.write_text("[rotor]\n")
    res = runner.invoke(main, ["bending", str(other), "-o", str(cfg)])
    assert res.exit_code == 2 and res.stderr == f"error: {cfg}: exists; use --force to overwrite\n"
    assert cfg.read_text() == "[rotor]\n"
    res = runner.invoke(main, ["bending", "--help"])
    assert res.exit_code == 0 and "[[bending]]" in res.output


def test_without_ross_the_test_skips_and_fails_on_ci(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match=r"pip install 'amb-codegen\[ross\]'"):
        _need_ross()
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true"):
        _need_ross()
