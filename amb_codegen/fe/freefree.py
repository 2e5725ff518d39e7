"""A free-free finite-element rotor (plain arrays) -> its rigid properties and bending modes.

The input is what any beam FE code assembles for a rotor without supports: the mass,
stiffness, damping and gyroscopic matrices over the lateral degrees of freedom of its nodes.
:class:`FreeFree` fixes their order, ``[x_0 .. x_n-1, beta_0 .. beta_n-1, y_0 .. y_n-1,
alpha_0 .. alpha_n-1]``: the displacements in the x-z plane and the rotations in it, then those
of the y-z plane. The sense of each rotation (``beta`` = +dx/dz or -dx/dz, likewise ``alpha``)
differs between codes; it is read from the stiffness matrix itself: a free-free model leaves a
rigid tilt (displacement z, rotation 1 at every node) unstrained for exactly one sign.

The bending modes are the plane's eigenvectors (K - w^2 M) phi = 0 without the two rigid-body
modes (translation and tilt, at w = 0), in slope coordinates (u, du/dz per node), normalised
to a chosen modal mass: phi^T M phi = modal mass. The modal gyroscopic coefficient is
g = phi^T P phi with P the gyroscopic matrix's block that couples the x-z plane to the y-z
plane, in the same coordinates: the polar inertia's quadratic form (sum of Ip theta^2 over
disks, integral of the shaft's polar inertia per length times phi'^2), positive for every mode.
A rigid tilt gives P's form the rotor's polar moment Ip, and M's its equatorial moment Ie.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from amb_codegen.errors import AmbError

Array = NDArray[np.float64]

#: Residual |K v| / (|K| |v|) of a rigid-body motion v above which the model is not free
#: (roundoff is ~1e-17 on ROSS shafts of 20-200 elements); a softer support than this catches
#: passes to the eigenvalue check (:data:`RIGID_SHARE`).
FREE_RESIDUAL = 1e-9
#: Relative difference tolerated between the x-z and y-z planes' matrices (an axisymmetric
#: rotor's planes are equal up to the assembly's roundoff).
SYMMETRY = 1e-9
#: The two rigid-body eigenvalues w^2 must be below this share of the first bending mode's:
#: on an unstrained rigid motion they are roundoff (~1e-11 of it).
RIGID_SHARE = 1e-6


class ModelError(AmbError):
    """The arrays are not a free-free axisymmetric rotor (exit 2); the message says why."""

    exit_code = 2


@dataclass(frozen=True, eq=False)
class FreeFree:
    """A free-free rotor's FE model over the lateral degrees of freedom of its n nodes.

    Attributes
    ----------
    z : ndarray, shape (n,)
        Axial positions of the nodes in the model's own coordinates [m], increasing.
    mass, stiffness, damping, gyroscopic : ndarray, shape (4n, 4n)
        M [kg, kg m, kg m^2], K [N/m ...], C (structural damping, zero if none) and G (the
        gyroscopic matrix: G * Omega is the force per velocity) over
        ``[x_i, beta_i, y_i, alpha_i]`` (each block n long).
    """

    z: Array
    mass: Array
    stiffness: Array
    damping: Array
    gyroscopic: Array


@dataclass(frozen=True, eq=False)
class Plane:
    """One lateral plane of a :class:`FreeFree` in slope coordinates ``[u_i, du/dz_i]``.

    ``polar`` is P: g = phi^T P phi for a mode phi of the plane (see the module docstring).
    """

    z: Array
    mass: Array
    stiffness: Array
    damping: Array
    polar: Array


@dataclass(frozen=True)
class Rigid:
    """The rotor as a rigid body: mass [kg], COG in model coordinates [m], Ie about the COG
    and Ip [kg m^2], all read from the FE matrices (rigid translation and tilt)."""

    mass: float
    cog: float
    Ie: float
    Ip: float


@dataclass(frozen=True, eq=False)
class Mode:
    """One bending mode of the plane, normalised to ``modal_mass``.

    ``shape`` is (u_i, du/dz_i) per node, ``[u_0 .. u_n-1, s_0 .. s_n-1]``; ``damping`` is
    phi^T C phi / (2 m w) (0 when the model has no damping); ``gyroscopic`` is g [kg].
    """

    frequency_hz: float
    modal_mass: float
    shape: Array
    damping: float
    gyroscopic: float


def _rigid_vectors(z: Array) -> tuple[Array, Array]:
    """Rigid translation and tilt about z = 0 in slope coordinates."""
    n = z.size
    return np.concatenate([np.ones(n), np.zeros(n)]), np.concatenate([z, np.ones(n)])


def _residual(k: Array, v: Array) -> float:
    return float(np.linalg.norm(k @ v) / (np.linalg.norm(k) * np.linalg.norm(v)))


def _slope_sign(k: Array, z: Array, plane: str) -> float:
    """+1 if the rotations are +du/dz, -1 if -du/dz; refuse a model that is not free."""
    n = z.size
    zc = z - z.mean()
    shift = np.concatenate([np.ones(n), np.zeros(n)])
    tilts = {s: np.concatenate([zc, np.full(n, s)]) for s in (1.0, -1.0)}
    sign = min(tilts, key=lambda s: _residual(k, tilts[s]))
    worst = max(_residual(k, shift), _residual(k, tilts[sign]))
    if worst > FREE_RESIDUAL:
        raise ModelError(
            f"the {plane} plane's stiffness strains a rigid motion (residual {worst:.1e}): "
            "the model is not free-free (a bearing, seal or support is left in it)"
        )
    return sign


def _close(a: Array, b: Array) -> bool:
    scale = max(float(np.abs(a).max()), float(np.abs(b).max()), np.finfo(float).tiny)
    return float(np.abs(a - b).max()) <= SYMMETRY * scale


def plane(model: FreeFree) -> Plane:
    """The x-z plane in slope coordinates, after checking the model is free and axisymmetric.

    Raises
    ------
    ModelError
        Shapes that do not fit, nodes not increasing, a rigid motion strained, planes that
        differ (not axisymmetric) or are coupled at standstill, a gyroscopic block that is not
        a symmetric form.
    """
    z = np.asarray(model.z, dtype=float)
    n = z.size
    mats = (model.mass, model.stiffness, model.damping, model.gyroscopic)
    if n < 2 or any(np.shape(m) != (4 * n, 4 * n) for m in mats):
        raise ModelError(f"the matrices must be {4 * n} x {4 * n} for {n} nodes (2 or more)")
    if not all(np.isfinite(m).all() for m in mats) or not np.isfinite(z).all():
        raise ModelError("the model holds a non-finite number")
    if np.any(np.diff(z) <= 0):
        raise ModelError("the node positions must increase along the axis")
    x, y = slice(0, 2 * n), slice(2 * n, 4 * n)
    sx = _slope_sign(model.stiffness[x, x], z, "x-z")
    sy = _slope_sign(model.stiffness[y, y], z, "y-z")
    tx = np.concatenate([np.ones(n), np.full(n, sx)])
    ty = np.concatenate([np.ones(n), np.full(n, sy)])

    def xx(m: Array) -> Array:
        return np.asarray(m[x, x] * np.outer(tx, tx), dtype=float)

    def yy(m: Array) -> Array:
        return np.asarray(m[y, y] * np.outer(ty, ty), dtype=float)

    for name, m in (("mass", model.mass), ("stiffness", model.stiffness)):
        if not _close(xx(m), yy(m)):
            raise ModelError(f"the two planes' {name} matrices differ: not an axisymmetric rotor")
        if np.abs(m[x, y]).max() > SYMMETRY * np.abs(m).max():
            raise ModelError(f"the {name} matrix couples the two planes: not an isotropic rotor")
    polar = model.gyroscopic[x, y] * np.outer(tx, ty)
    if not _close(polar, polar.T):
        raise ModelError("the gyroscopic matrix's plane coupling is not a symmetric form")
    _, tilt = _rigid_vectors(z)
    if float(tilt @ polar @ tilt) < 0:  # the other code's sense of rotation: Ip > 0
        polar = -polar
    return Plane(z, xx(model.mass), xx(model.stiffness), xx(model.damping), polar)


def rigid(p: Plane) -> Rigid:
    """Mass, COG, Ie about the COG and Ip of the rotor the plane's matrices describe."""
    shift, tilt = _rigid_vectors(p.z)
    m = float(shift @ p.mass @ shift)
    if not m > 0:
        raise ModelError(f"the rotor's mass from its mass matrix is {m:g} kg")
    cog = float(shift @ p.mass @ tilt) / m
    _, about = _rigid_vectors(p.z - cog)
    return Rigid(m, cog, float(about @ p.mass @ about), float(about @ p.polar @ about))


def modes(p: Plane, count: int, modal_mass: float) -> tuple[Mode, ...]:
    """The ``count`` lowest bending modes (rigid-body modes excluded), normalised to
    ``modal_mass``; each shape's sign makes the displacement at the first node (the end at
    the lowest z) positive.

    Raises
    ------
    ModelError
        The mass matrix is not positive definite, the model has fewer modes, or the two lowest
        eigenvalues are not rigid-body ones.
    """
    if not modal_mass > 0:
        raise ModelError(f"the modal mass must be > 0 kg, not {modal_mass:g}")
    n = p.z.size
    if count < 1 or count > 2 * n - 2:
        raise ModelError(f"the model has {2 * n - 2} bending modes per plane, not {count}")
    try:
        w2, vectors = scipy.linalg.eigh(p.stiffness, p.mass, subset_by_index=(0, count + 1))
    except np.linalg.LinAlgError as exc:
        raise ModelError(f"the mass matrix is not positive definite ({exc})") from exc
    if max(abs(w2[0]), abs(w2[1])) > RIGID_SHARE * w2[2]:
        raise ModelError(
            f"the two lowest eigenvalues w^2 = {w2[0]:.3g}, {w2[1]:.3g} rad^2/s^2 are not "
            f"rigid-body modes beside the first bending mode's {w2[2]:.3g}: the model is not "
            "free-free (a bearing, seal or support is left in it)"
        )
    out = []
    for w_sq, v in zip(w2[2:], vectors[:, 2:].T, strict=True):
        phi = v * np.sqrt(modal_mass / float(v @ p.mass @ v))
        if phi[0] < 0:
            phi = -phi
        w = float(np.sqrt(w_sq))
        out.append(
            Mode(
                frequency_hz=w / (2 * np.pi),
                modal_mass=modal_mass,
                shape=phi,
                damping=float(phi @ p.damping @ phi) / (2 * modal_mass * w),
                gyroscopic=float(phi @ p.polar @ phi),
            )
        )
    return tuple(out)


def displacement(p: Plane, shape: Array, z: float) -> float:
    """The shape's displacement at ``z`` (model coordinates, inside the rotor): the cubic
    Hermite interpolation of the element's end displacements and slopes (exact for a
    Euler-Bernoulli element's own shape functions)."""
    n = p.z.size
    k = int(np.clip(np.searchsorted(p.z, z, side="right") - 1, 0, n - 2))
    h = float(p.z[k + 1] - p.z[k])
    xi = (z - float(p.z[k])) / h
    weights = (
        1 - 3 * xi**2 + 2 * xi**3,
        h * (xi - 2 * xi**2 + xi**3),
        3 * xi**2 - 2 * xi**3,
        h * (xi**3 - xi**2),
    )
    values = (shape[k], shape[n + k], shape[k + 1], shape[n + k + 1])
    return float(sum(w * v for w, v in zip(weights, values, strict=True)))


def nodes(p: Plane, shape: Array) -> tuple[float, ...]:
    """Positions (model coordinates) where the shape's displacement crosses zero."""
    n = p.z.size
    out: list[float] = []
    for k in range(n - 1):
        h = float(p.z[k + 1] - p.z[k])
        u0, s0, u1, s1 = shape[k], h * shape[n + k], shape[k + 1], h * shape[n + k + 1]
        # u(xi) = a xi^3 + b xi^2 + s0 xi + u0 on [0, 1)
        a = 2 * u0 + s0 - 2 * u1 + s1
        b = -3 * u0 - 2 * s0 + 3 * u1 - s1
        for r in np.roots([a, b, s0, u0]):
            if abs(r.imag) < 1e-12 and 0 <= r.real < 1:
                out.append(float(p.z[k]) + h * float(r.real))
    return tuple(sorted(out))
