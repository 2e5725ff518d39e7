"""``amb_fixed.h``'s rounding shifts against the integer model's
(:mod:`amb_codegen.fixed`): ``amb_rshr64`` is ``rshr`` (half up) and ``amb_rshd64``,
the integrator's step without its two 64-bit negations, is ``-rshr(-x, n)`` (half down), over
every shift the helpers allow and the rounding's edges (exact halves, one either side, the
largest magnitudes of the proven bounds)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np

from amb_codegen.fixed import ACC_SUM_MAX, rshr
from tests import cbuild
from tests.cbuild import require

#: The helpers' shift range (amb_asr64: 0 <= n <= 62).
SHIFTS = range(63)
#: Random values per shift, and the generator's seed.
RANDOM_PER_SHIFT, SEED = 40, 20261216

DRIVER = r"""
#include <stdio.h>
#include "amb_fixed.h"
int main(void)
{
    long long x;
    unsigned n;
    while (scanf("%lld %u", &x, &n) == 2) {
        printf("%lld %lld\n", (long long)amb_rshr64((int64_t)x, (uint16_t)n),
               (long long)amb_rshd64((int64_t)x, (uint16_t)n));
    }
    return 0;
}
"""


def _cases() -> list[tuple[int, int]]:
    """(x, n): |x| < 2^62 (the helpers' contract, ACC_SUM_MAX), the halves of each shift and
    their neighbours, seeded random values."""
    rng = np.random.default_rng(SEED)
    top = ACC_SUM_MAX - 1
    out = []
    for n in SHIFTS:
        half = (1 << n) // 2
        edges = {0, 1, -1, top, -top, half, half - 1, half + 1, 3 * half, (1 << n) - 1}
        edges |= {-e for e in edges}
        out += [(x, n) for x in sorted(edges) if abs(x) <= top]
        out += [(int(x), n) for x in rng.integers(-top, top, size=RANDOM_PER_SHIFT)]
    return out


def test_rounding_shifts_match_the_model(default_c: cbuild.CBuild, tmp_path: Path) -> None:
    src = tmp_path / "rounding.c"
    src.write_text(DRIVER)
    exe = tmp_path / "rounding"
    cmd = [require("gcc"), "-std=c99", "-O2", *cbuild.STRICT, f"-I{default_c.out_dir}"]
    subprocess.run([*cmd, "-o", str(exe), str(src)], check=True, capture_output=True, text=True)
    cases = _cases()
    stdin = "".join(f"{x} {n}\n" for x, n in cases)
    run = subprocess.run([str(exe)], input=stdin, check=True, capture_output=True, text=True)
    got = [tuple(int(v) for v in line.split()) for line in run.stdout.splitlines()]
    want = [(rshr(x, n), -rshr(-x, n)) for x, n in cases]
    assert len(got) == len(cases)
    bad = [(c, g, w) for c, g, w in zip(cases, got, want, strict=True) if g != w]
    assert bad == [], bad[:5]
