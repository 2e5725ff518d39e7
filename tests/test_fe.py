"""Bending entries from plain FE arrays, without ROSS: a uniform Euler-Bernoulli beam assembled
here from the textbook Hermite element against its closed form (:mod:`tests.beam`)."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from numpy.typing import NDArray

from amb_codegen import config, fe
from amb_codegen.errors import ConfigError
from tests import beam

#: The default configuration's planes from the COG (COMMON's uniform-beam shape) [m].
PLANES = fe.Planes(actuator=(-0.099, -0.02), sensor=(-0.119, 0.0024), source="cfg.toml")
#: The uniform beam consistent with the default: L = sqrt(12 Ie / m) [m]; its steel-like
#: section: E I [N m^2], rho A [kg/m], rho J (polar, 2 I) [kg m].
LENGTH, EI, RHO_A, RHO_J = float(np.sqrt(12 * 0.0239 / 4.5)), 6.5e3, 17.8, 2 * 2.6e-4
#: Elements: the Hermite element's error falls as h^4; at 40 it leaves 1.3e-7 (mode 1) and
#: 1.0e-6 (mode 2) of the frequency, 2e-6 on the shape values and g (measured).
ELEMENTS = 40
#: Relative tolerance on frequencies, absolute on shape values (of order 1), relative on g:
#: a few times the discretisation's error above, far below any error of the conversion (a
#: wrong plane, origin, normalisation or mode moves them by 1e-2 or more).
FREQ_TOL, SHAPE_TOL = 5e-6, 1e-5

Array = NDArray[np.float64]


def _element(h: float) -> tuple[Array, Array, Array]:
    """Hermite beam element over (u0, s0, u1, s1): stiffness, consistent mass, int N'^T N'."""
    k = EI / h**3 * np.array(
        [[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
         [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]]
    )  # fmt: skip
    m = RHO_A * h / 420 * np.array(
        [[156, 22 * h, 54, -13 * h], [22 * h, 4 * h * h, 13 * h, -3 * h * h],
         [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h * h, -22 * h, 4 * h * h]]
    )  # fmt: skip
    r = 1 / (30 * h) * np.array(
        [[36, 3 * h, -36, 3 * h], [3 * h, 4 * h * h, -3 * h, -h * h],
         [-36, -3 * h, 36, -3 * h], [3 * h, -h * h, -3 * h, 4 * h * h]]
    )  # fmt: skip
    return k, m, r


def model(
    z0: float = 0.0,
    n: int = ELEMENTS,
    end_mass: float = 0.0,
    beta: float = -1.0,
    alpha: float = 1.0,
    damping: tuple[float, float] = (0.0, 0.0),
) -> fe.FreeFree:
    """The beam from z0 to z0 + LENGTH in FreeFree's order; ``beta`` / ``alpha``: the sense
    of the stored rotations (+-du/dz, as codes differ); ``end_mass`` lumped at the last
    node; ``damping`` (a, b): C = a M + b K."""
    z = z0 + np.linspace(0, LENGTH, n + 1)
    nn = n + 1
    k2, m2, p2 = (np.zeros((2 * nn, 2 * nn)) for _ in range(3))
    for e in range(n):
        k, m, r = _element(float(z[e + 1] - z[e]))
        dofs = [e, nn + e, e + 1, nn + e + 1]
        for a, big in ((k, k2), (m, m2), (RHO_J * r, p2)):
            big[np.ix_(dofs, dofs)] += a
    m2[n, n] += end_mass
    sx = np.outer(*2 * [np.concatenate([np.ones(nn), np.full(nn, beta)])])
    sy = np.outer(*2 * [np.concatenate([np.ones(nn), np.full(nn, alpha)])])
    sxy = np.outer(np.concatenate([np.ones(nn), np.full(nn, beta)]),
                   np.concatenate([np.ones(nn), np.full(nn, alpha)]))  # fmt: skip
    zero = np.zeros((2 * nn, 2 * nn))
    mass = np.block([[sx * m2, zero], [zero, sy * m2]])
    stiff = np.block([[sx * k2, zero], [zero, sy * k2]])
    # G Omega couples the planes, skew: x-z's row gets +P y', y-z's row -P x' (one sense)
    gyro = np.block([[zero, sxy * p2], [-(sxy * p2).T, zero]])
    return fe.FreeFree(z, mass, stiff, damping[0] * mass + damping[1] * stiff, gyro)


def _closed(pos: float, mode: int = 1) -> float:
    """The closed-form shape (mean square 1) at ``pos`` from the COG, the end at -L/2 > 0."""
    return float(beam.phi(LENGTH / 2 + pos, LENGTH, mode))


@pytest.fixture(scope="module")
def uniform() -> fe.Conversion:
    return fe.convert(model(z0=0.3), PLANES, count=2)


def test_frequencies_against_the_closed_form(uniform: fe.Conversion) -> None:
    for k, e in enumerate(uniform.entries, start=1):
        expected = beam.omega(k, LENGTH, EI, RHO_A) / (2 * np.pi)
        assert e.frequency_hz == pytest.approx(expected, rel=FREQ_TOL), k


def test_shape_at_the_planes_against_the_closed_form(uniform: fe.Conversion) -> None:
    """Normalised to the beam's mass (mean phi^2 = 1): the closed form's own values, and the
    four-digit values derived for the default's planes (1.7339, 1.0027, -1.1051, -1.2140)."""
    first = uniform.entries[0]
    assert first.modal_mass == pytest.approx(RHO_A * LENGTH, rel=1e-12)
    for k, e in enumerate(uniform.entries, start=1):
        got = (*e.actuator, *e.sensor)
        want = [_closed(p, k) for p in (*PLANES.actuator, *PLANES.sensor)]
        assert got == pytest.approx(want, abs=SHAPE_TOL), k
    # four digits: half a unit of the last one
    assert first.sensor == pytest.approx((1.7339, -1.2140), abs=5e-5)
    assert first.actuator == pytest.approx((1.0027, -1.1051), abs=5e-5)


def test_gyroscopic_coefficient_and_rigid_body(uniform: fe.Conversion) -> None:
    ip = RHO_J * LENGTH
    for k, e in enumerate(uniform.entries, start=1):
        assert e.gyroscopic == pytest.approx(beam.g_uniform(LENGTH, k, ip), rel=SHAPE_TOL), k
    body = uniform.rigid
    # a rigid translation and tilt are exact in the Hermite element: roundoff only
    mass = RHO_A * LENGTH
    assert body.mass == pytest.approx(mass, rel=1e-12)
    assert body.cog == pytest.approx(0.3 + LENGTH / 2, rel=1e-12)
    assert body.Ie == pytest.approx(mass * LENGTH**2 / 12, rel=1e-10)
    assert body.Ip == pytest.approx(ip, rel=1e-10)
    assert uniform.ends == pytest.approx((-LENGTH / 2, LENGTH / 2), rel=1e-12)


def test_nodes_and_the_rigid_modes_left_out(uniform: fe.Conversion) -> None:
    """The first entry is the first bending mode (two nodes), not a rigid-body mode."""
    for k, found in enumerate(uniform.nodes, start=1):
        want = [x - LENGTH / 2 for x in beam.zeros(LENGTH, k)]
        assert found == pytest.approx(want, abs=1e-6), k  # 40 elements: the shape to 5e-7


def test_rotation_senses_and_origin_do_not_matter(uniform: fe.Conversion) -> None:
    moved = model(z0=-1.0, beta=1.0, alpha=-1.0)
    other = fe.convert(moved, PLANES, count=2)
    for a, b in zip(uniform.entries, other.entries, strict=True):
        # two eigen-solutions: within the bounds of _eigen_errors (ten times them); the
        # gyroscopic coefficient is quadratic in the shape, the modal mass its normalization
        shape_err, freq_err = _eigen_errors(moved, b)
        size = max(abs(v) for v in (*b.actuator, *b.sensor))
        assert b.frequency_hz == pytest.approx(a.frequency_hz, rel=10 * freq_err)
        assert b.modal_mass == pytest.approx(a.modal_mass, rel=1e-12)
        assert b.gyroscopic == pytest.approx(a.gyroscopic, rel=20 * shape_err / size)
        assert (*b.actuator, *b.sensor) == pytest.approx(
            (*a.actuator, *a.sensor), abs=10 * shape_err
        )


def test_modal_mass_scales_the_shape(uniform: fe.Conversion) -> None:
    e = fe.convert(model(z0=0.3), PLANES, modal_mass=1.0).entries[0]
    scale = np.sqrt(1.0 / (RHO_A * LENGTH))  # phi^T M phi = modal mass: phi ~ sqrt(it)
    assert e.modal_mass == 1.0
    assert e.sensor == pytest.approx(tuple(scale * v for v in uniform.entries[0].sensor), rel=1e-9)
    assert e.gyroscopic == pytest.approx(scale**2 * uniform.entries[0].gyroscopic, rel=1e-9)


def test_flip_reads_a_mirrored_model_alike() -> None:
    """A rotor with a mass at one end, modelled the other way round and flipped, gives the
    same entries: the planes are mapped through the COG, not through the model's origin."""
    heavy = model(end_mass=0.5 * RHO_A * LENGTH)
    n = heavy.z.size
    rev = np.arange(n)[::-1]
    order = np.concatenate([rev, n + rev, 2 * n + rev, 3 * n + rev])
    sign = np.concatenate([np.ones(n), -np.ones(n), np.ones(n), -np.ones(n)])  # d/dz reverses

    def mirror(a: Array) -> Array:
        return np.asarray(a[np.ix_(order, order)] * np.outer(sign, sign))

    mirrored = fe.FreeFree(
        -heavy.z[::-1], *(mirror(a) for a in (heavy.mass, heavy.stiffness, heavy.damping))
        , mirror(heavy.gyroscopic)
    )  # fmt: skip
    a = fe.convert(heavy, PLANES).entries[0]
    b = fe.convert(mirrored, PLANES, flip=True).entries[0]
    # two eigen-solutions of mirrored models, each accurate to the bounds of _eigen_errors:
    # 1.1e-8 of the shape's values and 3.5e-9 of the frequency here (the mass matrix's
    # condition 4e8 included); seen 1.3e-9 and 1.8e-9 with OpenBLAS's Sandybridge kernels,
    # 1e-12 with its Haswell ones. Ten times the bounds, on both.
    shape_err, freq_err = _eigen_errors(heavy, a)
    shape = (*a.actuator, *a.sensor)
    assert (*b.actuator, *b.sensor) == pytest.approx(shape, abs=10 * shape_err)
    assert b.frequency_hz == pytest.approx(a.frequency_hz, rel=10 * freq_err)
    # and the heavy end shifts the nodes: not the uniform beam's symmetric pair
    nodes = fe.convert(heavy, PLANES).nodes[0]
    assert abs(nodes[0] + nodes[1]) > 1e-3


def _eigen_errors(m: fe.FreeFree, e: config.BendingMode) -> tuple[float, float]:
    """The bounds of one computed mode's errors from a backward-stable symmetric solver, for
    ``A = L^-1 K L^-T`` (``M = L L^T``): the shape's (sin theta <= eps |A|_2 / gap, in the
    units of its values: times the largest) and the frequency's relative error (Weyl:
    |d w^2| <= eps |A|_2, so |df| / f <= eps |A|_2 / (2 w^2));
    gap the distance of the mode's w^2 to the other eigenvalues but its x/y twin."""
    L = np.linalg.cholesky(m.mass)
    Li = np.linalg.inv(L)
    A = Li @ m.stiffness @ Li.T
    norm = float(np.linalg.norm(A, 2))
    w2 = (2 * np.pi * e.frequency_hz) ** 2
    lam = np.linalg.eigvalsh((A + A.T) / 2)
    others = lam[np.abs(lam - w2) > 1e-6 * w2]  # the mode and its x/y twin left out
    gap = float(np.min(np.abs(others - w2)))
    size = max(abs(v) for v in (*e.actuator, *e.sensor))
    eps = float(np.finfo(float).eps)
    return eps * norm / gap * size, eps * norm / (2 * w2)


def test_rayleigh_damping_is_projected() -> None:
    """C = a M + b K: the modal damping ratio is a / (2 w) + b w / 2."""
    a, b = 2.0, 1e-6
    e = fe.convert(model(damping=(a, b)), PLANES).entries[0]
    w = 2 * np.pi * e.frequency_hz
    assert e.damping == pytest.approx(a / (2 * w) + b * w / 2, rel=1e-9)
    assert fe.convert(model(), PLANES).entries[0].damping == fe.DEFAULT_DAMPING


def test_refusals() -> None:
    good = model()
    supported = good.stiffness.copy()
    n = good.z.size
    supported[0, 0] += 1e3  # a soft bearing at the first node, both planes
    supported[2 * n, 2 * n] += 1e3
    with pytest.raises(fe.ModelError, match=r"not rigid-body modes.*not free-free"):
        fe.convert(fe.FreeFree(good.z, good.mass, supported, good.damping, good.gyroscopic), PLANES)
    supported[0, 0] += 1e8  # a stiff one: the rigid motions are strained beyond roundoff
    supported[2 * n, 2 * n] += 1e8
    with pytest.raises(fe.ModelError, match=r"strains a rigid motion.*not free-free"):
        fe.convert(fe.FreeFree(good.z, good.mass, supported, good.damping, good.gyroscopic), PLANES)
    skewed = good.stiffness.copy()
    skewed[2 * n :, 2 * n :] *= 1.01
    with pytest.raises(fe.ModelError, match="not an axisymmetric"):
        fe.convert(fe.FreeFree(good.z, good.mass, skewed, good.damping, good.gyroscopic), PLANES)
    far = fe.Planes(actuator=(-0.099, -0.02), sensor=(-0.2, 0.0024), source="cfg.toml")
    with pytest.raises(ConfigError, match=r"^cfg\.toml: sensor\.A\.position: -0\.2 m is outside"):
        fe.convert(good, far)
    with pytest.raises(fe.ModelError, match="bending modes per plane"):
        fe.convert(model(n=2), PLANES, count=5)  # 3 nodes: 6 - 2 rigid = 4


def test_toml_text_parses_to_the_entries(uniform: fe.Conversion) -> None:
    text = fe.toml_text(uniform.entries, fe.describe(uniform, PLANES))
    doc = tomllib.loads(text)
    assert set(doc) == {"bending"} and len(doc["bending"]) == 2
    for got, e in zip(doc["bending"], uniform.entries, strict=True):
        assert set(got) == {f for f in e.__dataclass_fields__}
        for key, value in got.items():
            # six significant digits: half a unit of the sixth
            assert np.asarray(value) == pytest.approx(np.asarray(getattr(e, key)), rel=5e-6)
