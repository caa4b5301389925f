import itertools

import numpy as np
import pytest

from cosim.batch.sampling import (
    Discrete,
    IntUniform,
    Normal,
    Uniform,
    grid_cell,
    grid_size,
    lhs_unit,
    range_values,
    run_seed,
    sample,
)


def grid_cells(dists) -> list[tuple]:
    """The full factorial product of the distributions' grid values, listed."""
    return list(itertools.product(*(d.grid_values() for d in dists)))


DISTS = {"a": Uniform(10.0, 20.0), "b": Discrete((1, 2, 3)), "c": Normal(5.0, 1.0)}


@pytest.mark.parametrize("method", ["random", "lhs"])
def test_sampling_is_deterministic(method):
    a = sample(DISTS, method, 50, 42)
    b = sample(DISTS, method, 50, 42)
    c = sample(DISTS, method, 50, 43)
    assert a == b
    assert a != c
    assert all(10 <= r["a"] <= 20 and r["b"] in (1, 2, 3) for r in a)
    assert all(type(r["a"]) is float and type(r["b"]) is int for r in a)


def test_random_run_values_do_not_depend_on_run_count():
    assert sample(DISTS, "random", 10, 7) == sample(DISTS, "random", 30, 7)[:10]


def test_run_seeds():
    seeds = [run_seed(42, i) for i in range(1000)]
    assert seeds == [run_seed(42, i) for i in range(1000)]
    assert len(set(seeds)) == 1000
    assert all(0 <= s < 2 ** 31 for s in seeds)
    assert run_seed(43, 0) != run_seed(42, 0)


@pytest.mark.parametrize("n", [1, 7, 100])
def test_lhs_stratification(n):
    u = lhs_unit(n, 3, 5)
    for j in range(3):
        strata = np.floor(u[:, j] * n).astype(int)
        assert sorted(strata) == list(range(n))      # one point in each of the n strata
    rows = sample({"x": Uniform(0.0, 100.0)}, "lhs", 20, 5)
    assert sorted(int(r["x"] // 5) for r in rows) == list(range(20))
    # a discrete dimension under LHS: the values come out as evenly as n allows
    rows = sample({"k": Discrete((1, 2, 3, 4))}, "lhs", 40, 9)
    assert [sum(r["k"] == v for r in rows) for v in (1, 2, 3, 4)] == [10, 10, 10, 10]


@pytest.mark.parametrize("n,d,seed", [(1, 1, 0), (7, 3, 5), (100, 4, 123), (60, 2, 2016)])
def test_lhs_draws_are_scipys(n, d, seed):
    """lhs_unit computes scipy.stats.qmc.LatinHypercube's design itself (importing scipy.stats
    costs a second per batch): the same numbers, bit for bit, for the batch's generator; a
    scipy that changed its algorithm shows here (the bundled LHS tables would change with it)."""
    from scipy.stats import qmc

    from cosim.batch.sampling import _KEY_LHS, _rng
    try:
        engine = qmc.LatinHypercube(d=d, rng=_rng(seed, _KEY_LHS))
    except TypeError:
        pytest.skip("scipy < 1.15 (no rng=): its LHS draws from the generator itself")
    ref = engine.random(n)
    assert np.array_equal(lhs_unit(n, d, seed), ref)
    assert not np.array_equal(lhs_unit(n, d, seed + 1), ref)


def test_grid_cycles_full_factorial():
    d = {"r": Discrete(tuple(range_values(0, 600, 100)), "range"), "c": Discrete((20, 22))}
    cells = grid_cells(list(d.values()))
    assert len(cells) == 14 and cells[0] == (0, 20) and cells[1] == (0, 22)
    rows = sample(d, "grid", 28, 1)
    assert [tuple(r.values()) for r in rows] == cells + cells


def test_range_values():
    assert range_values(0, 600, 100) == [0, 100, 200, 300, 400, 500, 600]
    assert range_values(0.0, 1.0, 0.1)[-1] == 1.0 and len(range_values(0.0, 1.0, 0.1)) == 11
    assert range_values(0.1, 0.3, 0.1) == [0.1, 0.2, 0.3]
    assert range_values(1, 2, 5) == [1]


def test_normal_inverse_cdf_and_degenerate_cases():
    assert Normal(10.0, 2.0).from_unit(0.5) == pytest.approx(10.0)
    assert Normal(10.0, 2.0).from_unit(0.975) == pytest.approx(10.0 + 1.959964 * 2.0, rel=1e-6)
    assert Normal(3.0, 0.0).from_unit(0.3) == 3.0
    assert Normal(3.0, 0.0, min=4.0).from_unit(0.3) == 4.0     # std 0 outside the bounds
    # one bound: the median of N(10, 2) truncated below at 9 is above 10 (not 10, as clipping)
    t = Normal(10.0, 2.0, min=9.0)
    assert t.from_unit(0.0) >= 9.0
    assert t.from_unit(0.5) > 10.0


def test_bounded_normal_is_truncated_not_clipped():
    """N(20, 3) within [18, 22] (the issue's example): clipping put 51 % of the draws on the
    bounds; the truncated law puts none there, and its mean and sd are the truncated law's
    (mean 20 by symmetry, sd 1.1207 from scipy.stats.truncnorm), not N(20, 3)'s."""
    from scipy.stats import truncnorm

    d = Normal(20.0, 3.0, min=18.0, max=22.0)
    v = np.array([r["v"] for r in sample({"v": d}, "random", 20000, 11)])
    assert v.min() > 18.0 and v.max() < 22.0
    assert np.mean((v < 18.0 + 1e-6) | (v > 22.0 - 1e-6)) == 0.0
    law = truncnorm(-2 / 3, 2 / 3, loc=20.0, scale=3.0)
    assert v.mean() == pytest.approx(law.mean(), abs=0.03)          # 20
    assert v.std() == pytest.approx(law.std(), abs=0.02)            # 1.1207
    # asymmetric bounds: the mean moves away from the nearer bound, as the truncated law's
    d2 = Normal(20.0, 3.0, min=19.0, max=30.0)
    v2 = np.array([r["v"] for r in sample({"v": d2}, "lhs", 5000, 3)])
    law2 = truncnorm(-1 / 3, 10 / 3, loc=20.0, scale=3.0)
    assert v2.min() > 19.0
    assert v2.mean() == pytest.approx(law2.mean(), abs=0.03)
    assert v2.std() == pytest.approx(law2.std(), abs=0.03)
    vals = [r["c"] for r in sample(DISTS, "random", 4000, 3)]
    assert np.mean(vals) == pytest.approx(5.0, abs=0.1) and np.std(vals) == pytest.approx(1.0, abs=0.1)


def test_int_uniform_gives_the_values_of_its_listed_form_without_listing_them():
    lazy, listed = IntUniform(3, 17), Discrete(tuple(range(3, 18)), "int_uniform")
    us = [k / 997 for k in range(997)] + [1.0 - 1e-12]
    assert [lazy.from_unit(u) for u in us] == [listed.from_unit(u) for u in us]
    assert lazy.grid_values() == listed.grid_values() and lazy.count() == 15
    huge = IntUniform(0, 10**12)            # listing it would take terabytes
    vals = [r["n"] for r in sample({"n": huge}, "random", 200, 4)]
    assert all(0 <= v <= 10**12 for v in vals) and len(set(vals)) == 200


def test_grid_cells_are_indexed_without_listing_the_grid():
    d = [Discrete(tuple(range_values(0, 600, 100)), "range"), Discrete((20, 22, 25)), IntUniform(1, 4)]
    cells = grid_cells(d)
    values = [x.grid_values() for x in d]
    assert [grid_cell(values, i) for i in range(len(cells))] == cells
    assert grid_size(d) == len(cells) == 84
    # a grid of 10**15 cells, of which a batch with `runs: 5` uses the first five
    big = {p: Discrete(tuple(range(100_000)), "range") for p in "abc"}
    rows = sample(big, "grid", 5, 1)
    assert [tuple(r.values()) for r in rows] == [(0, 0, k) for k in range(5)]
    assert grid_size(list(big.values())) == 10**15
