"""Stepping releases the GIL: another Python thread keeps running during a long step."""

from __future__ import annotations

import signal
import threading
import time

import numpy as np
import pytest

from formation import Simulation

from conftest import WORLDS


def test_step_releases_the_gil():
    # 23 robots (Test 1's world with 22 followers): 20000 steps take a good fraction of a second.
    sim = Simulation.from_file(WORLDS / "thesis" / "test01_cubic_log.toml", overrides={"world.map": "open22.png"})
    stamps: list[float] = []
    stop = threading.Event()

    def count() -> None:
        while not stop.is_set():
            stamps.append(time.perf_counter())

    thread = threading.Thread(target=count)
    thread.start()
    try:
        while not stamps:
            time.sleep(0.001)
        t0 = time.perf_counter()
        sim.step(20000)
        t1 = time.perf_counter()
    finally:
        stop.set()
        thread.join()
    assert sim.steps_taken == 20000
    # Without the GIL released the thread could run only at the edges of the call (a switch
    # interval, 5 ms, either side); require increments well inside it.
    d = t1 - t0
    inside = [s for s in stamps if t0 + 0.2 * d < s < t1 - 0.2 * d]
    assert d > 0.05, f"the step was too short ({d:.3f} s) to tell"
    assert len(inside) > 100, f"the counter advanced {len(inside)} times during {d:.3f} s of stepping"


def test_run_callback_holds_the_gil_only_for_the_callback():
    sim = Simulation.from_file(WORLDS / "thesis" / "test08.toml")
    calls = []
    sim.run(2000, every=500, callback=lambda s: calls.append(threading.current_thread().name))
    assert calls == ["MainThread"] * 4


def test_a_long_step_can_be_interrupted():
    import _thread

    sim = Simulation.from_file(WORLDS / "thesis" / "test08.toml")
    # Python's own Ctrl-C handler, even where the harness started us with SIGINT ignored (a
    # background job of a non-interactive shell): there interrupt_main would do nothing.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    timer = threading.Timer(0.2, _thread.interrupt_main)
    timer.start()
    t0 = time.perf_counter()
    try:
        with pytest.raises(KeyboardInterrupt):
            sim.step(10**12)
    finally:
        timer.cancel()
        signal.signal(signal.SIGINT, previous)
    assert time.perf_counter() - t0 < 10.0
    # The simulation stays usable, and counts the steps it took.
    assert sim.steps_taken > 0
    sim.step(1)


def test_a_simulation_is_used_by_one_thread_at_a_time():
    sim = Simulation.from_file(WORLDS / "thesis" / "test01_cubic_log.toml", overrides={"world.map": "open22.png"})
    n = sim.n_robots
    reads: list[np.ndarray] = []
    errors: list[RuntimeError] = []
    stop = threading.Event()

    def read() -> None:
        while not stop.is_set():
            try:
                reads.append(sim.positions)
            except RuntimeError as e:  # already borrowed: the other thread is stepping
                errors.append(e)
                return

    thread = threading.Thread(target=read)
    thread.start()
    try:
        while not reads and thread.is_alive():  # the reader is running before the step starts
            time.sleep(0.001)
        while True:
            try:
                sim.step(20000)
                break
            except RuntimeError as e:  # the reader held it for a read just then: the step did not start
                assert "borrow" in str(e) and sim.steps_taken == 0, e
    finally:
        stop.set()
        thread.join()
    assert sim.steps_taken == 20000
    # The step keeps the simulation borrowed while the GIL is released, so the reader,
    # spinning all along, was told it is busy (and stopped); before that it read whole
    # states, and it never crashed the interpreter.
    assert errors, f"the reader never met the stepping simulation ({len(reads)} reads, none refused)"
    assert "borrow" in str(errors[0]), errors
    assert reads and all(p.shape == (n, 2) and np.isfinite(p).all() for p in reads)


def test_callback_may_use_the_simulation():
    sim = Simulation.from_file(WORLDS / "thesis" / "test08.toml")
    seen = []

    def cb(s: Simulation) -> None:
        seen.append(s.steps_taken)
        s.set_leader_velocity((0.5, 0.0))

    assert sim.run(30, every=10, callback=cb) == 30
    assert seen == [10, 20, 30]
