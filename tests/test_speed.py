"""The build's shortcuts change nothing but the time: the zero-order holds kept and rescaled,
the controller's blocks shared between plants, the eigenvalues solved in worker threads and
kept per matrix."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest

from amb_codegen import admit, config, design, model
from amb_codegen.law import statespace
from amb_codegen.verify import corners, loops
from tests import helpers

#: Seed of the random matrix stacks.
SEED = 11
#: A rescaled zero-order hold against a new expm: both within expm's round-off of the exact one.
RESCALED = 1e-13


@pytest.fixture(scope="module")
def cfg() -> config.Config:
    """The default with a small table (the loops' count does not matter here)."""
    c = admit.load(None)
    return helpers.pinned(replace(c, schedule=replace(c.schedule, points=6)))


@pytest.fixture(scope="module")
def des(cfg: config.Config) -> design.Design:
    return design.design(cfg)


def _plants_equal(a: model.DiscretePlants, b: model.DiscretePlants) -> bool:
    return all(
        np.array_equal(getattr(a, f.name), getattr(b, f.name))
        if isinstance(getattr(a, f.name), np.ndarray)
        else getattr(a, f.name) == getattr(b, f.name)
        for f in fields(a)
    )


def test_kept_zoh_is_a_copy_equal_to_the_bit(cfg: config.Config) -> None:
    plant = model.loop_plant(cfg, "normal")
    speeds = np.linspace(0.0, cfg.speed_max, 7)
    fresh = model.discretize(plant, speeds, cfg.Ts, cache=False)
    first = model.discretize(plant, speeds, cfg.Ts)
    first.Phi[:] = 0.0  # a caller's writes do not reach the kept copy
    again = model.discretize(plant, speeds, cfg.Ts)
    assert _plants_equal(again, fresh)
    assert again.Phi is not model.discretize(plant, speeds, cfg.Ts).Phi
    other = model.discretize(plant, speeds, 0.5 * cfg.Ts)  # Ts is part of the key
    assert _plants_equal(other, model.discretize(plant, speeds, 0.5 * cfg.Ts, cache=False))
    assert not np.array_equal(other.Phi, fresh.Phi)


@pytest.mark.parametrize("bandwidth", [1500.0, 0.0])
@pytest.mark.parametrize("mode", model.MODE_NAMES)
def test_rescaled_zoh_is_the_zoh_of_the_other_current_gains(
    cfg: config.Config, mode: str, bandwidth: float
) -> None:
    c = replace(cfg, amplifier=replace(cfg.amplifier, bandwidth_hz=bandwidth))
    other = corners.perturb(c, {"ki_A": 0.1, "ki_B": -0.1})
    speeds = np.linspace(0.0, c.speed_max, 5)
    base_plant, other_plant = model.loop_plant(c, mode), model.loop_plant(other, mode)
    base = model.discretize(base_plant, speeds, c.Ts, cache=False)
    got = model.rescaled(base_plant, base, other_plant)
    assert got is not None
    want = model.discretize(other_plant, speeds, c.Ts, cache=False)
    for f in ("Phi", "Gamma", "Gd", "Gw"):
        a, b = getattr(got, f), getattr(want, f)
        scale = np.abs(b).max()
        assert np.allclose(a, b, rtol=0.0, atol=RESCALED * scale), f
        assert np.array_equal(a == 0.0, b == 0.0), f  # the structural zeros stay zeros
    # a plant that differs in more than the current gains is discretized anew
    heavier = model.loop_plant(corners.perturb(other, {"mass": 0.1}), mode)
    assert model.rescaled(base_plant, base, heavier) is None


@pytest.mark.parametrize("delay", [0, 1])
@pytest.mark.parametrize("mode", model.MODE_NAMES)
def test_shared_controller_blocks_close_the_loop_to_the_bit(
    cfg: config.Config, des: design.Design, mode: str, delay: int
) -> None:
    lp = loops.mode_loops(cfg, des.modes[mode])
    ctl = lp.controller(cfg.Ts)
    want = statespace.closed_loop_io(lp.Phi, lp.Gamma, lp.Gd, lp.C, ctl, delay, lp.Gw).A
    assert np.array_equal(statespace.closed_loop(lp.Phi, lp.Gamma, lp.C, ctl, delay), want)
    # another corner's plants through the same blocks (one controller for every corner)
    corner = loops.same_loops_on(corners.perturb(cfg, {"mass": 0.1}), lp, des.modes[mode])
    [A, B] = loops.loop_matrix_stacks([(lp, delay), (corner, delay)], cfg.Ts)
    assert np.array_equal(A, loops.loop_matrices(lp, cfg.Ts, delay))
    assert np.array_equal(B, loops.loop_matrices(corner, cfg.Ts, delay))


@pytest.mark.parametrize("cores", [1, 2, 3])
def test_eigvals_each_equals_one_call_per_stack_to_the_bit(
    monkeypatch: pytest.MonkeyPatch, cores: int
) -> None:
    rng = np.random.default_rng(SEED)
    stacks = [rng.standard_normal((n, 7, 7)) for n in (3 * loops.TASK + 5, 0, 1, loops.TASK)]
    stacks.append(rng.standard_normal((40, 4, 4)))
    stacks[2] = stacks[2] + np.swapaxes(stacks[2], 1, 2)  # only real eigenvalues
    monkeypatch.setattr(loops, "cores", lambda: cores)
    got = loops.eigvals_each(iter(stacks), [False, True, True])
    assert len(got) == len(stacks)
    for z, A in zip(got, stacks, strict=True):
        assert z.dtype == np.complex128 and z.shape == A.shape[:2]
        if A.shape[0]:
            assert np.array_equal(z, np.linalg.eigvals(A).astype(np.complex128))


def test_kept_eigenvalues_are_solved_once_and_equal_to_the_bit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rng = np.random.default_rng(SEED + 1)
    A = rng.standard_normal((9, 5, 5))
    first = loops.eigvals_kept(A)
    assert np.array_equal(first, np.linalg.eigvals(A).astype(np.complex128))
    first[:] = 0.0  # the caller's copy
    solved: list[int] = []
    real = np.linalg.eigvals

    def counting(M: np.ndarray) -> np.ndarray:
        solved.append(M.shape[0])
        return real(M)

    monkeypatch.setattr(np.linalg, "eigvals", counting)
    B = np.concatenate([A[[4, 2]], rng.standard_normal((3, 5, 5))])
    z = loops.eigvals_kept(B)
    assert solved == [3]  # only the three new matrices
    assert np.array_equal(z, real(B).astype(np.complex128))


def test_screen_is_each_corners_loops_closed_alone(cfg: config.Config, des: design.Design) -> None:
    """The corners made one at a time, closed with shared blocks and solved in the workers:
    each corner's figures are those of its own loops closed and solved directly (to the bit
    where its plant is discretized, to the rescaled ZOH's round-off where it shares one)."""
    ms = des.modes["fault_A"]
    scr = corners.screen(cfg, ms)
    assert len(scr.loops) == len(scr.box) == len(scr.judged.z)
    for k, c in enumerate(scr.box):
        lp = loops.mode_loops(c.cfg, ms)
        z = np.linalg.eigvals(loops.loop_matrices(lp, cfg.Ts, cfg.verify.delay_periods))
        got = scr.judged.z[k]
        if k == 0:
            assert np.array_equal(got, z)
        scale = np.abs(z).max(axis=1, keepdims=True)
        assert np.allclose(np.sort_complex(got), np.sort_complex(z), rtol=0, atol=1e-12 * scale)
