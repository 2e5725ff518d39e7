"""Result dataclasses of the analysis stage, and the tolerance and grid they report.

Every result is a frozen dataclass: :class:`Analysis` holds one :class:`ModeAnalysis` per
mode, which lists every :class:`Unreachable` speed (with its :class:`RemedyTrial` changes),
the smallest :class:`Margin` of reachability and observability, the standstill conditions of
eq. (20) (:class:`StandstillConditions`) and the closed forms of eqs. (29)/(34)
(:class:`ClosedForm`).
"""

from __future__ import annotations

from dataclasses import dataclass

#: Refined PBH margin below which a mode counts as unreachable (unobservable). At a true rank
#: drop the refined margin is round-off, ~1e-13 (the scaled matrices have entries of order one);
#: a weakly anisotropic rotor (a few per cent) keeps margins of order 1e-3 to 1e-2. 1e-8 sits
#: well between the two (the refinement uses the exact SVD, resolving ~1e-15).
RANK_TOL = 1e-8

#: Grid points over [0, speed.max] for the scan (both ends included). The scaled A(Omega) moves
#: by ~(Ip/Ie)/w0 ~ 2e-3 per rad/s, so a dip of the margin from its background (~0.1) down to a
#: rank drop is ~50 rad/s wide or more: far wider than the ~1 rad/s spacing of the default.
GRID_POINTS = 1000


@dataclass(frozen=True)
class Margin:
    """A PBH margin and where it occurs.

    Attributes
    ----------
    value : float
        Smallest singular value of the scaled PBH matrix (dimensionless, 0 = rank drop).
    speed_rad_s : float
        Rotor speed Omega [rad/s].
    eigenvalue : complex
        The eigenvalue of ``A(Omega)`` at which it occurs [1/s].
    """

    value: float
    speed_rad_s: float
    eigenvalue: complex

    @property
    def mode_rad_s(self) -> float:
        """Angular frequency |Im lambda| of that eigenvalue [rad/s]."""
        return abs(self.eigenvalue.imag)


@dataclass(frozen=True)
class RemedyTrial:
    """The margin near an unreachable speed after one trial change of the configuration.

    Attributes
    ----------
    change : str
        ``"anisotropy_A"``, ``"anisotropy_B"`` or ``"cog_between"``.
    description : str
        The changed values, in words.
    margin : Margin
        Smallest margin found after the change (near the speed, or over the whole range for
        ``cog_between``).
    restores : bool
        ``margin.value >= RANK_TOL``.
    """

    change: str
    description: str
    margin: Margin
    restores: bool


@dataclass(frozen=True)
class Unreachable:
    """One speed at which a mode's plant ``(A(Omega), B)`` loses reachability.

    Attributes
    ----------
    speed_rad_s : float
        Omega of the rank drop [rad/s] (refined to ~1e-6 rad/s).
    mode_rad_s : float
        |Im lambda| of the unreachable eigenvalue [rad/s].
    node_position_m : float or None
        Axial position (from the COG) of the node of the unreachable mode's x-z shape
        ``x(z) = x_s + z beta`` (right eigenvector); None if the shape has no real node.
    cause : str
        The physical cause, in words.
    remedy : str
        What restores reachability, with the numbers that show it.
    eq29_speed_rad_s : float or None
        Closed-form speed of eq. (29) where it applies (isotropic dead bearing, real root).
    eq34_mode_rad_s : float or None
        Closed-form |Im lambda| of eq. (34) where it applies (isotropic dead bearing).
    margin : float
        The refined PBH margin at the point.
    eigenvalue : complex
        The unreachable eigenvalue [1/s].
    node_at_working_bearing : bool
        The node lies at the working bearing (within NODE_RTOL * L).
    stabilizable : bool
        The unreachable eigenvalue lies strictly in the left half plane (it never does for the
        undamped model: the unreachable whirl is marginally stable, eq. 33).
    remedy_bearings : tuple of str
        Bearings whose anisotropy (ANISOTROPY_STEP more in one direction) restores
        reachability.
    trials : tuple of RemedyTrial
        The trial changes behind ``remedy`` (empty when ``remedy`` refers to an earlier entry).
    until_rad_s : float or None
        For a band of lost reachability (a degenerate rotor, e.g. a dead bearing without
        negative stiffness): its upper end; ``speed_rad_s`` is then the lower end.
    """

    speed_rad_s: float
    mode_rad_s: float
    node_position_m: float | None
    cause: str
    remedy: str
    eq29_speed_rad_s: float | None
    eq34_mode_rad_s: float | None
    margin: float = 0.0
    eigenvalue: complex = 0j
    node_at_working_bearing: bool = False
    stabilizable: bool = False
    remedy_bearings: tuple[str, ...] = ()
    trials: tuple[RemedyTrial, ...] = ()
    until_rad_s: float | None = None


@dataclass(frozen=True)
class StandstillConditions:
    """The closed-form conditions of eq. (20) at Omega = 0 for one mode.

    For a fault mode the node condition is ``dead = -I_e / (working m)`` (fault_A:
    ``a = -I_e/(b m)``; fault_B: ``b = -I_e/(a m)``); the normal mode has none.

    Attributes
    ----------
    a_equals_b : bool
        Both actuators at the same place (unreachable; the configuration rejects it).
    node_condition : bool or None
        The rigid-body mode with its node at the working bearing is an eigenmode (unreachable).
    dead_position_m : float or None
        Position of the dead bearing (a or b).
    node_condition_position_m : float or None
        ``-I_e / (w m)``, w the working bearing's position; None if w = 0.
    c_equals_d : bool
        Both sensors at the same place (unobservable; the configuration rejects it).
    reachable_by_eq20 : bool
        Neither reachability condition of eq. (20) holds.
    observable_by_eq20 : bool
        ``c != d``.
    reach_margin : float
        Numerical PBH reachability margin at Omega = 0.
    obs_margin : float
        Numerical PBH observability margin at Omega = 0.
    """

    a_equals_b: bool
    node_condition: bool | None
    dead_position_m: float | None
    node_condition_position_m: float | None
    c_equals_d: bool
    reachable_by_eq20: bool
    observable_by_eq20: bool
    reach_margin: float
    obs_margin: float

    @property
    def reachable(self) -> bool:
        """Numerically reachable at standstill."""
        return self.reach_margin >= RANK_TOL

    @property
    def observable(self) -> bool:
        """Numerically observable at standstill."""
        return self.obs_margin >= RANK_TOL


@dataclass(frozen=True)
class ClosedForm:
    """Eqs. (29) and (34) for a fault mode (dead bearing d, working bearing w).

    Attributes
    ----------
    applies : bool
        The dead bearing is isotropic (the closed forms assume it).
    working_between : bool
        The working bearing lies strictly between the COG and the dead bearing,
        ``w (d - w) > 0``: only then eq. (29) has a real root.
    eq29_speed_rad_s : float or None
        ``|Omega_uc|`` of eq. (29); 0 when eq. (20) holds; None when imaginary or not
        applicable.
    eq29_in_range : bool
        ``eq29_speed_rad_s`` lies within [0, speed.max].
    eq34_mode_rad_s : float or None
        ``|Im lambda|`` of eq. (34) (0 when lambda is real); None when not applicable or when
        eq. (29) has no root (eq. 34 describes the unreachable mode only).
    eq34_eigenvalue : complex or None
        The eigenvalue of eq. (34) with Im >= 0 and Re >= 0 (its partner is its negative).
    """

    applies: bool
    working_between: bool
    eq29_speed_rad_s: float | None
    eq29_in_range: bool
    eq34_mode_rad_s: float | None
    eq34_eigenvalue: complex | None = None


@dataclass(frozen=True)
class ModeAnalysis:
    """Reachability and observability of one mode over [0, speed.max].

    Attributes
    ----------
    mode : str
        ``normal``, ``fault_A`` or ``fault_B``.
    working_bearing : str
        ``"AB"``, ``"B"`` or ``"A"``.
    dead_bearing : str or None
        ``"A"``, ``"B"`` or None (normal).
    unreachable : tuple of Unreachable
        Every speed of lost reachability, ascending.
    observable : bool
        Observable over the whole range.
    min_reachability : Margin
        Smallest reachability margin over the range.
    min_observability : Margin
        Smallest observability margin over the range.
    unobservable_speeds_rad_s : tuple of float
        Speeds of lost observability (empty whenever c != d).
    standstill : StandstillConditions
        Eq. (20) for this mode.
    closed_form : ClosedForm or None
        Eqs. (29), (34) for a fault mode; None for normal.
    """

    mode: str
    working_bearing: str
    dead_bearing: str | None
    unreachable: tuple[Unreachable, ...]
    observable: bool
    min_reachability: Margin
    min_observability: Margin
    unobservable_speeds_rad_s: tuple[float, ...]
    standstill: StandstillConditions
    closed_form: ClosedForm | None

    @property
    def reachable(self) -> bool:
        """Reachable at every speed of the range."""
        return not self.unreachable


@dataclass(frozen=True)
class Analysis:
    """The analysis of every mode.

    Attributes
    ----------
    modes : dict of str to ModeAnalysis
        Keys ``normal``, ``fault_A``, ``fault_B``.
    speed_max_rad_s : float
        Top of the analysed range.
    source : str
        Configuration file name.
    length_scale_m : float
        ``L`` of the state scaling.
    frequency_scale_rad_s : float
        ``w0`` of the state scaling.
    grid_points : int
        Points of the speed scan.
    tolerance : float
        :data:`RANK_TOL`.
    """

    modes: dict[str, ModeAnalysis]
    speed_max_rad_s: float
    source: str
    length_scale_m: float
    frequency_scale_rad_s: float
    grid_points: int = GRID_POINTS
    tolerance: float = RANK_TOL
