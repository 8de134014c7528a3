"""The buffer pool: memory is handed out again only when nobody can see it, and grids evaluated
into recycled (poisoned) memory are exactly the grids evaluated into fresh memory."""

import threading

import numpy as np
import pytest
from numpy.testing import assert_array_equal

from gripdb.core import pneumatics as pn
from gripdb.core.buffers import ALIGN_BYTES, BufferPool, aligned_empty

MIB = 1 << 20


def _address(arr: np.ndarray) -> int:
    return arr.__array_interface__["data"][0]


def test_a_dropped_buffer_is_reused_and_a_live_one_is_not():
    pool = BufferPool(max_bytes=64 * MIB, min_bytes=0)
    a = pool.empty((500, 500), float)                # 2 MB
    b = pool.empty((500, 500), float)
    assert not np.shares_memory(a, b)
    where_a = _address(a)
    del a
    c = pool.empty((500, 500), float)
    assert _address(c) == where_a and pool.reused == 1 and pool.allocated == 2
    assert c.shape == (500, 500) and c.dtype == float and c.flags.c_contiguous and c.flags.writeable


def test_any_view_keeps_its_buffer_in_use():
    pool = BufferPool(max_bytes=64 * MIB, min_bytes=0)
    a = pool.empty((1000, 100), float)
    row = a[10]                                      # a view
    as_bytes = memoryview(a[20:30])                  # a buffer export of another view
    reshaped = a.reshape(-1)[5:].view(np.int64)      # a view of a view, other dtype
    held = [row, as_bytes, reshaped]
    del a
    for keep in range(len(held)):
        fresh = pool.empty((1000, 100), float)
        for other in held:
            assert not np.shares_memory(fresh, np.asarray(other)), keep
        del fresh
        held.pop(0)
    assert pool.reused >= 1                          # once nothing held it, it came back


def test_small_and_huge_requests_are_not_pooled_and_the_cap_holds():
    pool = BufferPool(max_bytes=8 * MIB, min_bytes=MIB)
    small = pool.empty((10,), float)
    huge = pool.empty((2 * MIB,), float)             # 16 MB > cap
    assert small.shape == (10,) and huge.shape == (2 * MIB,)
    assert pool.allocated == 0 and pool.bytes_held == 0
    live = [pool.empty((MIB // 8 * 3,), float) for _ in range(4)]      # 3 MB each; only two fit
    assert pool.bytes_held <= 8 * MIB
    assert pool.allocated == 2 and pool.unpooled == 2
    assert all(not np.shares_memory(x, y) for i, x in enumerate(live) for y in live[i + 1:])
    del live
    # free ones are evicted to make room for a different size
    other = pool.empty((MIB // 8 * 7,), float)       # 7 MB
    assert pool.bytes_held <= 8 * MIB and other.base is not None


def test_a_request_that_cannot_fit_with_its_alignment_evicts_nothing():
    pool = BufferPool(max_bytes=MIB, min_bytes=0)
    for _ in range(3):
        pool.empty((1000,), float)                        # three free buffers
    held = pool.bytes_held
    just_under = pool.empty((MIB // 8,), float)          # ≤ cap, but not with the 64 alignment bytes
    assert just_under.nbytes == MIB and pool.bytes_held == held and pool.unpooled == 1


def test_every_array_starts_on_a_cache_line():
    """Pooled, recycled, too small and too large alike: the data starts on a 64-byte boundary
    (numpy alone guarantees 16), and views at an offset into the buffer do not shift later ones."""
    pool = BufferPool(max_bytes=8 * MIB, min_bytes=MIB)
    arrays = [pool.empty((10,), float), pool.empty((2 * MIB,), float), pool.empty((MIB // 8 * 3 + 1,), float),
              pool.empty((MIB + 3,), np.int8), pool.empty((MIB + 5,), np.bool_)]
    del arrays[2]
    arrays.append(pool.empty((MIB // 8 * 3,), float))          # recycled
    assert pool.reused == 1
    arrays.append(aligned_empty((7, 3), np.int8))
    assert all(_address(a) % ALIGN_BYTES == 0 for a in arrays)
    assert ALIGN_BYTES == 64


def test_slack_keeps_a_small_request_off_a_large_buffer():
    pool = BufferPool(max_bytes=64 * MIB, min_bytes=0, slack=2.0)
    big = pool.empty((4 * MIB,), np.uint8)
    where = _address(big)
    del big
    small = pool.empty((MIB,), np.uint8)             # 4× smaller: a new buffer
    assert _address(small) != where
    half = pool.empty((3 * MIB,), np.uint8)          # within 2×: the big one again
    assert _address(half) == where


def test_threads_never_share_a_buffer():
    pool = BufferPool(max_bytes=256 * MIB, min_bytes=0)
    errors = []

    def work(seed: int) -> None:
        rng = np.random.default_rng(seed)
        for _ in range(200):
            n = int(rng.integers(1, 4)) * 65_536
            arr = pool.empty((n,), float)
            arr.fill(seed)
            if not (arr == seed).all():              # someone else wrote into it
                errors.append(seed)
            del arr

    threads = [threading.Thread(target=work, args=(s,)) for s in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors and pool.reused > 0


def _problem(seed: int) -> dict:
    rng = np.random.default_rng(seed)
    k = 40
    return dict(dead_volume_cm3=rng.uniform(80.0, 600.0, k), system_leak_rate_mbar_s=np.r_[0.0, rng.uniform(0, 150, k - 1)],
                suction_flow_l_min=rng.uniform(20.0, 200.0, k), air_consumption_l_min=rng.uniform(40.0, 400.0, k),
                process_time_s=rng.uniform(0.5, 30.0, k), max_vacuum_mbar=rng.uniform(600.0, 900.0, k),
                required_minimum_mbar=rng.uniform(100.0, 500.0, k),
                target_mbar=np.linspace(100.0, 900.0, 60), minimum_mbar=np.linspace(50.0, 850.0, 55))


@pytest.mark.parametrize("details", [False, True])
def test_grid_in_recycled_poisoned_memory_equals_grid_in_fresh_memory(details):
    pool = BufferPool(max_bytes=256 * MIB, min_bytes=0)
    first = pn.evaluate_grid(**_problem(1), buffers=pool, cycle_details=details)
    _ = first.full_cycles                            # the lazy details take pool memory too
    for arr in (first.air_consumption_l, first.ejector_on_time_s, first.full_cycles, first.leak_fraction,
                first.reevacuation_fraction):
        arr.fill(12345.0)                            # poison: a cell left unwritten would show it
    first.reason.fill(-7)
    first.feasible.fill(True)
    reused_before = pool.reused
    del first, arr
    second = pn.evaluate_grid(**_problem(2), buffers=pool, cycle_details=details)
    _ = second.full_cycles
    assert pool.reused > reused_before               # it really ran in the recycled memory
    fresh = pn.evaluate_grid(**_problem(2), buffers=None, cycle_details=True)
    for name in ("air_consumption_l", "ejector_on_time_s", "full_cycles", "leak_fraction", "reevacuation_fraction",
                 "reason", "feasible"):
        assert_array_equal(getattr(second, name), getattr(fresh, name), err_msg=name)
    assert np.isfinite(fresh.air_consumption_l).any() and (~np.isfinite(fresh.air_consumption_l)).any()


def test_grids_kept_by_the_caller_are_not_overwritten():
    pool = BufferPool(max_bytes=256 * MIB, min_bytes=0)
    kept = pn.evaluate_grid(**_problem(3), buffers=pool)
    copy = kept.air_consumption_l.copy()
    for seed in range(4, 8):
        pn.evaluate_grid(**_problem(seed), buffers=pool)
    assert_array_equal(kept.air_consumption_l, copy)


def test_bad_pool_settings_raise():
    with pytest.raises(ValueError):
        BufferPool(slack=0.5)
