"""Thread counts and Python threads: identical results for 1, 2 and 4 workers; two Python
threads on two executors give the one-at-a-time results and run at the same time (the GIL is
released while a kernel runs); two threads sharing one executor take turns."""
import threading
import time

import numpy as np
import pytest

import parvis


CALLS = {
    "cvf": lambda l, r, ex: parvis.stereo_cvf(l, r, num_disparities=16, executor=ex),
    "ssd-lr": lambda l, r, ex: parvis.stereo_ssd(l, r, num_disparities=16, lr_check=True,
                                                 executor=ex),
    "harris": lambda l, r, ex: parvis.harris(l, window=5, executor=ex),
    "register": lambda l, r, ex: parvis.register_images(l, r, executor=ex)[0],
    "hog": lambda l, r, ex: parvis.hog_detect(np.concatenate([l, l], axis=1), executor=ex)[0],
}


@pytest.mark.parametrize("name", CALLS)
def test_identical_for_1_2_4_workers(pair, name):
    results = [CALLS[name](*pair, parvis.Executor(threads=t)) for t in (1, 2, 4)]
    for r in results[1:]:
        np.testing.assert_array_equal(r, results[0])


def test_active_workers_knob(pair):
    ex = parvis.Executor(threads=3)
    assert ex.threads == 3 and ex.active_workers == 3
    ex.active_workers = 1
    one = CALLS["cvf"](*pair, ex)
    ex.active_workers = 3
    np.testing.assert_array_equal(one, CALLS["cvf"](*pair, ex))
    with pytest.raises(ValueError):
        ex.active_workers = 4


def run_in_threads(target, n):
    errors = []

    def wrap(i):
        try:
            target(i)
        except BaseException as e:  # noqa: B036 - reported below
            errors.append(e)

    threads = [threading.Thread(target=wrap, args=(i,)) for i in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert not errors, errors


def test_two_threads_two_executors_same_results_and_both_progress(pair):
    left, right = pair
    serial = parvis.stereo_cvf(left, right, num_disparities=16, executor=parvis.Executor(1))
    executors = [parvis.Executor(threads=1), parvis.Executor(threads=1)]
    spans = [[], []]
    outputs = [[], []]

    def work(i):
        for _ in range(3):
            t0 = time.perf_counter()
            outputs[i].append(parvis.stereo_cvf(left, right, num_disparities=16,
                                                executor=executors[i]))
            spans[i].append((t0, time.perf_counter()))

    run_in_threads(work, 2)
    for out in outputs:
        assert len(out) == 3
        for d in out:
            np.testing.assert_array_equal(d, serial)
    # Both made progress at once: some call of thread 0 overlaps some call of thread 1 in time,
    # which cannot happen unless the GIL is released while the kernel runs.
    overlaps = [min(a1, b1) - max(a0, b0) for a0, a1 in spans[0] for b0, b1 in spans[1]]
    assert max(overlaps) > 0, (spans, overlaps)


def test_python_runs_while_a_kernel_runs(pair):
    # A pure-Python counter thread keeps counting during a long kernel call.
    left, right = pair
    big_l, big_r = np.tile(left, (2, 2, 1)), np.tile(right, (2, 2, 1))
    count = [0]
    stop = threading.Event()

    def counter():
        while not stop.is_set():
            count[0] += 1

    t = threading.Thread(target=counter)
    t.start()
    time.sleep(0.01)
    before = count[0]
    parvis.stereo_cvf(big_l, big_r, num_disparities=32, executor=parvis.Executor(1))
    during = count[0] - before
    stop.set()
    t.join()
    assert during > 1000, during


def test_threads_sharing_one_executor_take_turns(pair):
    left, right = pair
    ex = parvis.Executor(threads=2)
    expected = parvis.stereo_ssd(left, right, num_disparities=16, executor=ex)
    results = []

    def work(i):
        for _ in range(4):
            results.append(parvis.stereo_ssd(left, right, num_disparities=16, executor=ex))

    run_in_threads(work, 3)
    assert len(results) == 12
    for r in results:
        np.testing.assert_array_equal(r, expected)


def test_default_executor_is_shared_safely(pair):
    left, right = pair
    expected = parvis.harris(left)
    results = []
    run_in_threads(lambda i: results.extend(parvis.harris(left) for _ in range(5)), 3)
    assert len(results) == 15
    for r in results:
        np.testing.assert_array_equal(r, expected)
