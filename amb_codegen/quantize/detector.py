"""The current-residual fault detector's numbers: expected-current model and CUSUM threshold.

Part of :mod:`amb_codegen.quantize`, the one package that owns number conversion. The generated
C (``templates/amb_fault.c.j2``) and its integer model (:mod:`amb_codegen.host.intmodel`) run,
per coil, two models of the current the coil should carry, fed with the coil's saturated
references: the amplifier's first-order lag ``e+ = e + alpha (i_ref - e)`` with
``alpha = 1 - exp(-2 pi f_a Ts)`` (``amplifier.bandwidth_hz``), and the same lag with its step
limited to ``amplifier.slew_rate * Ts``. The current measured at period ``k`` is what the
reference of period ``k - 1`` produced (host timing) or of ``k - 2`` (a firmware with one more
period of delay): the same models one period later, so the band is the hull of both models at
``k`` and ``k - 1``. A coil's residual is its measured current's distance from that band.

The models' step is ``floor((i_ref - e) alpha_q / 2^ALPHA_BITS)`` (:data:`ALPHA_BITS`): it
loses less than ``f = 1 - gcd(alpha_q, 2^ALPHA_BITS) / 2^ALPHA_BITS`` uA a period against the
same models in real arithmetic with ``alpha = alpha_q / 2^ALPHA_BITS``; the lag multiplies an
error by ``1 - alpha`` and the slew limit only holds it, so from the same start the integer
models stay below the real ones by less than ``f / alpha`` (:attr:`Detector.model_error`).
The band's edges move down by as much, which the fault-timing verification
(:mod:`amb_codegen.verify.touchdown`) and the false-alarm threshold below take into account.

Each coil keeps a one-sided CUSUM (Page 1954) of its residual: ``S+ = max(0, S + r - kappa)``,
the allowance ``kappa`` being ``fault.residual_allowance``; the actuator is declared dead when
``S`` reaches ``h`` (its evidence is not updated after that until a recovery).

The threshold ``h`` follows from the false-alarm target. A healthy coil's residual is at most
the current noise ``|w|``, ``w`` white Gaussian of rms ``sigma = noise.current_rms``, plus the
models' error (the band holds the noiseless current). By Lundberg's inequality a CUSUM
excursion starting in a period reaches ``h`` with probability at most ``exp(-theta h)``,
``theta > 0`` the root of ``E[exp(theta (|w| - kappa'))] = 2 exp(theta^2 sigma^2 / 2)
Phi(theta sigma) exp(-theta kappa') = 1`` with ``kappa'`` the allowance less the models'
error; over ``N = fault.false_alarm_periods`` periods the probability of any false declaration
is at most ``N exp(-theta h)``, so ``h = ln(N / p) / theta`` with
``p = fault.false_alarm_probability``. ``h`` is at least ``kappa``
(:data:`MIN_LIMIT_ALLOWANCES`). A period's residual counts at most ``kappa + ceil(h / M)``
(``M = fault.residual_min_periods``), so the CUSUM needs at least ``M`` periods to declare and
no single corrupted current sample can; the clip only lowers the statistic, so the false-alarm
bound still holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import scipy.optimize
import scipy.special

from amb_codegen.config import Config
from amb_codegen.errors import ConfigError
from amb_codegen.fixed import raw_limit, round_half_up
from amb_codegen.interface import CUR_PER_A

#: Fraction bits of the lag's step ``alpha`` (the int64 product ``(i_ref - e) * alpha`` is
#: shifted right by this many, rounding towards -inf).
ALPHA_BITS = 16
#: The CUSUM threshold is at least this many allowances: a margin against current outliers
#: the Gaussian model does not have (one residual must exceed twice the allowance).
MIN_LIMIT_ALLOWANCES = 1.0


@dataclass(frozen=True)
class Detector:
    """The detector's design (physical) and its integer constants.

    Attributes
    ----------
    alpha : float
        Step of the first-order lag per period, ``1 - exp(-2 pi f_a Ts)``.
    alpha_q : int
        ``alpha`` with :data:`ALPHA_BITS` fraction bits.
    slew : int
        Largest step of the slew-limited model per period [uA] (``amplifier.slew_rate * Ts``;
        twice the reference range when no slew rate is declared: no limit).
    allowance : int
        CUSUM allowance ``kappa`` [uA].
    limit : int
        CUSUM threshold ``h`` [uA periods].
    clip : int
        Largest residual a period counts [uA], ``allowance + ceil(limit / M)``.
    amp_periods : int
        Consecutive periods an ``amp_fault`` bit must be set to count.
    sigma : float
        Current noise rms [A] the threshold assumes.
    theta : float
        Lundberg exponent [1/A] (``inf`` without current noise).
    false_alarm_bound : float
        ``N exp(-theta h)``: bound of the probability of any false declaration in
        ``fault.false_alarm_periods`` healthy periods (quantized ``h``).
    """

    alpha: float
    alpha_q: int
    slew: int
    allowance: int
    limit: int
    clip: int
    amp_periods: int
    sigma: float
    theta: float
    false_alarm_bound: float

    @property
    def model_error(self) -> float:
        """:func:`model_error` of ``alpha_q`` [uA]."""
        return model_error(self.alpha_q)

    @property
    def allowance_a(self) -> float:
        """``kappa`` [A]."""
        return self.allowance / CUR_PER_A

    @property
    def limit_a(self) -> float:
        """``h`` [A periods]."""
        return self.limit / CUR_PER_A


def model_error(alpha_q: int) -> float:
    """Bound [uA] by which the integer models with step ``alpha_q`` stay below the same models
    in real arithmetic (``alpha = alpha_q / 2^ALPHA_BITS``, the same references, the same
    start): ``f / alpha``, ``f = 1 - gcd(alpha_q, 2^ALPHA_BITS) / 2^ALPHA_BITS`` the largest
    fraction a step's floor drops (module docstring); 0 where no step drops one."""
    one = 1 << ALPHA_BITS
    if alpha_q == 0:
        return 0.0
    return (1.0 - math.gcd(alpha_q, one) / one) * one / alpha_q


def lag_step(bandwidth_hz: float, Ts: float) -> float:
    """``1 - exp(-2 pi f_a Ts)``: the first-order lag's step per period (1: ideal)."""
    return 1.0 - math.exp(-2.0 * math.pi * bandwidth_hz * Ts)


def lundberg_exponent(sigma: float, kappa: float) -> float:
    """The root ``theta > 0`` [1/A] of ``E[exp(theta (|w| - kappa))] = 1``, ``w ~ N(0, sigma)``.

    ``inf`` for ``sigma = 0``; ``nan`` when the allowance does not exceed the mean noise
    magnitude ``sigma sqrt(2 / pi)`` (the CUSUM then drifts up: no root).
    """
    if sigma == 0.0:
        return math.inf
    c = kappa / sigma
    if c <= math.sqrt(2.0 / math.pi):
        return math.nan

    def g(x: float) -> float:  # ln E[exp(x (|w| - kappa) / sigma)], x = theta sigma
        return math.log(2.0) + x * x / 2.0 + float(scipy.special.log_ndtr(x)) - x * c

    hi = 2.0 * c + 2.0
    while g(hi) <= 0.0:
        hi *= 2.0
    x = scipy.optimize.brentq(g, 1e-9, hi, xtol=1e-12)
    return float(x) / sigma


def detector(cfg: Config) -> Detector:
    """The detector of ``cfg``: model step, slew, allowance, threshold, flag qualification.

    Raises
    ------
    ConfigError
        ``fault.residual_allowance`` does not exceed the mean current-noise magnitude.
    """
    f, amp = cfg.fault, cfg.amplifier
    sigma = cfg.noise.current_rms
    kappa = f.residual_allowance
    alpha = lag_step(amp.bandwidth_hz, cfg.Ts)
    alpha_q = round_half_up(alpha * (1 << ALPHA_BITS))
    error = model_error(alpha_q) / CUR_PER_A
    theta = lundberg_exponent(sigma, kappa - error)
    if math.isnan(theta):
        raise ConfigError(
            cfg.source,
            "fault.residual_allowance",
            f"must exceed the mean current-noise magnitude noise.current_rms * sqrt(2/pi) = "
            f"{sigma * math.sqrt(2.0 / math.pi):.4g} A, got {kappa:g}: a healthy coil's "
            "evidence would grow without bound",
        )
    n, p = f.false_alarm_periods, f.false_alarm_probability
    h = math.log(n / p) / theta if math.isfinite(theta) else 0.0
    h = max(h, MIN_LIMIT_ALLOWANCES * kappa)
    limit = math.ceil(h * CUR_PER_A)  # rounded up: the false-alarm bound holds
    iref = raw_limit(cfg.limits.current_max, CUR_PER_A)
    slew = raw_limit(amp.slew_rate * cfg.Ts, CUR_PER_A) if amp.slew_rate > 0.0 else 2 * iref
    limit = max(limit, 1)
    allowance = raw_limit(kappa, CUR_PER_A)
    m = f.residual_min_periods
    bound = n * math.exp(-theta * limit / CUR_PER_A) if math.isfinite(theta) else 0.0
    return Detector(
        alpha=alpha,
        alpha_q=alpha_q,
        slew=max(slew, 1),
        allowance=allowance,
        limit=limit,
        clip=allowance + -(-limit // m),
        amp_periods=f.amp_fault_periods,
        sigma=sigma,
        theta=theta,
        false_alarm_bound=bound,
    )
