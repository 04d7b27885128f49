"""The Simulation API: constructors, array shapes and dtypes, copies, stepping, callbacks,
operator input, metrics."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

import formation
from formation import Simulation

from conftest import BLACK, TEST08, tiny_pixels


@pytest.fixture
def sim() -> Simulation:
    return Simulation.from_file(TEST08, seed=1)


def test_package_exports():
    assert formation.Simulation is formation._formation.Simulation
    assert isinstance(formation.__version__, str) and formation.__version__
    assert repr(Simulation.from_file(TEST08)).startswith("Simulation(n_robots=5, n_followers=4")


def test_shapes_and_dtypes(sim: Simulation):
    n = sim.n_robots
    assert (n, sim.n_followers, sim.n_bearings) == (5, 4, 8)
    assert sim.leader_is_body
    sim.step(3)
    for name, shape in [
        ("positions", (n, 2)),
        ("velocities", (n, 2)),
        ("hp_positions", (n, 2)),
        ("headings", (n,)),
        ("radii", (n,)),
        ("sonar_readings", (n, sim.n_bearings)),
        ("leader_position", (2,)),
        ("leader_velocity", (2,)),
    ]:
        a = getattr(sim, name)
        assert isinstance(a, np.ndarray), name
        assert a.dtype == np.float64, name
        assert a.shape == shape, name
        assert a.flags.c_contiguous and a.flags.writeable, name
    assert isinstance(sim.time, float) and sim.time == pytest.approx(0.03)
    assert isinstance(sim.steps_taken, int) and sim.steps_taken == 3
    assert isinstance(sim.seed, int) and sim.seed == 1
    assert np.all(sim.radii == 0.25)
    # The leader robot is row 0.
    assert np.array_equal(sim.positions[0], sim.leader_position)
    readings = sim.sonar_readings
    assert np.all((readings > 0) | np.isinf(readings))


def test_arrays_are_copies(sim: Simulation):
    p = sim.positions
    p[:] = 0.0
    assert not np.array_equal(sim.positions, p)
    before = sim.positions
    sim.step(10)
    assert not np.array_equal(sim.positions, before), "a step moves the robots"
    assert sim.positions is not sim.positions


def test_virtual_leader_is_not_a_body():
    sim = Simulation.from_file(TEST08, overrides={"leader.kind": "virtual"})
    assert not sim.leader_is_body
    assert (sim.n_robots, sim.n_followers) == (4, 4)
    assert sim.positions.shape == (4, 2)
    assert sim.sonar_readings.shape == (4, 8)
    assert sim.leader_position.shape == (2,)


def test_from_toml_and_from_dict_match_from_file(sim: Simulation):
    text = TEST08.read_text()
    base = TEST08.parent
    a = Simulation.from_toml(text, base_dir=base, seed=1)
    b = Simulation.from_dict(tomllib.loads(text), base_dir=str(base), seed=1)
    for s in (sim, a, b):
        s.step(200)
    assert np.array_equal(sim.positions, a.positions)
    assert np.array_equal(sim.positions, b.positions)
    assert sim.scenario_toml() == a.scenario_toml() == b.scenario_toml()


def test_from_dict_accepts_numpy_and_paths(tiny_world: Path):
    d = tomllib.loads(tiny_world.read_text())
    d["world"]["map"] = tiny_world.parent / "tiny.png"  # a Path, absolute
    d["leader"]["path"] = np.array([[15.0, 5.0]])
    d["leader"]["speed"] = np.float32(0.5)
    d["sim"] = {"steps": np.int64(10), "stop_when_arrived": np.bool_(False)}
    sim = Simulation.from_dict(d)
    effective = tomllib.loads(sim.scenario_toml())
    assert effective["leader"]["path"] == [[15.0, 5.0]]
    assert effective["leader"]["speed"] == 0.5
    assert effective["sim"]["steps"] == 10


def test_from_dict_rejects_values_without_toml(tiny_world: Path):
    d = tomllib.loads(tiny_world.read_text())
    d["leader"]["speed"] = None
    with pytest.raises(TypeError, match=r"leader\.speed.*NoneType"):
        Simulation.from_dict(d, base_dir=tiny_world.parent)
    d["leader"]["speed"] = 1.0
    d["world"][3] = "x"
    with pytest.raises(TypeError, match="keys must be str"):
        Simulation.from_dict(d, base_dir=tiny_world.parent)


def test_overrides_and_seed():
    sim = Simulation.from_file(
        TEST08,
        seed=7,
        overrides={
            "links.vehicle.xi": 0.4,
            "leader.kind": "virtual",
            "sim.stop_when_arrived": True,
            "sim.steps": 12,
            "leader.path": [[20.0, 10.0]],
        },
    )
    s = tomllib.loads(sim.scenario_toml())
    assert s["links"]["vehicle"]["xi"] == 0.4
    assert s["leader"]["kind"] == "virtual"
    assert s["sim"]["stop_when_arrived"] is True
    assert s["sim"]["steps"] == 12
    assert s["sim"]["seed"] == 7 == sim.seed
    assert s["leader"]["path"] == [[20.0, 10.0]]
    # A string that looks like a number stays a string (and is then a type error).
    with pytest.raises(formation.ScenarioError):
        Simulation.from_file(TEST08, overrides={"sim.steps": "12"})


def test_step_and_run_count_steps(sim: Simulation):
    sim.step()
    sim.step(4)
    assert sim.steps_taken == 5
    assert sim.run(10) == 10
    assert sim.steps_taken == 15
    sim.step(0)
    assert sim.steps_taken == 15


def test_run_callback_every(sim: Simulation):
    seen: list[tuple[int, np.ndarray]] = []
    taken = sim.run(25, every=10, callback=lambda s: seen.append((s.steps_taken, s.positions)))
    assert taken == 25
    # After 10 and 20 steps, and once more at the end.
    assert [k for k, _ in seen] == [10, 20, 25]
    other = Simulation.from_file(TEST08, seed=1)
    other.step(20)
    assert np.array_equal(seen[1][1], other.positions)


def test_run_callback_exception_propagates(sim: Simulation):
    class Stop(Exception):
        pass

    def cb(s: Simulation) -> None:
        if s.steps_taken >= 6:
            raise Stop

    with pytest.raises(Stop):
        sim.run(100, every=3, callback=cb)
    assert sim.steps_taken == 6


def test_run_argument_errors(sim: Simulation):
    with pytest.raises(ValueError, match="every"):
        sim.run(10, every=0)
    with pytest.raises(TypeError, match="callable"):
        sim.run(10, callback=3)  # type: ignore[arg-type]
    # A count out of range is an OverflowError whose traceback names the argument (a note).
    for call, name in [
        (lambda: sim.step(-1), "n"),
        (lambda: sim.run(2**64), "n"),
        (lambda: sim.run(5, every=-1), "every"),
        (lambda: sim.reset(-3), "seed"),
    ]:
        with pytest.raises(OverflowError) as info:
            call()
        assert f"while processing '{name}'" in getattr(info.value, "__notes__", []), name


def test_run_stops_when_arrived(tiny_world: Path):
    goal = {"goal.center": [12.0, 5.0], "goal.radius": 30.0, "sim.stop_when_arrived": True}
    sim = Simulation.from_file(tiny_world, overrides=goal)
    assert sim.run(100) == 0  # everyone starts inside the goal
    assert sim.steps_taken == 0
    sim.step(5)  # step() always steps
    assert sim.steps_taken == 5
    m = sim.metrics()
    assert m["arrived"] == 2 and m["arrived_fraction"] == 1.0


def test_reset_reproduces(sim: Simulation):
    sim.step(300)
    first = sim.positions
    m1 = sim.metrics()
    sim.reset()
    assert sim.steps_taken == 0 and sim.time == 0.0
    sim.step(300)
    assert np.array_equal(sim.positions, first)
    m2 = sim.metrics()
    m1.pop("wall_time_s")
    m2.pop("wall_time_s")
    assert m1 == m2


def test_reset_seed_changes_random_forces():
    noisy = {"random.min": -5.0, "random.max": 5.0}
    sim = Simulation.from_file(TEST08, seed=1, overrides=noisy)
    sim.step(200)
    seed1 = sim.positions
    sim.reset(seed=2)
    assert sim.seed == 2
    sim.step(200)
    seed2 = sim.positions
    assert not np.array_equal(seed1, seed2)
    sim.reset(seed=1)
    sim.step(200)
    assert np.array_equal(sim.positions, seed1)
    fresh = Simulation.from_file(TEST08, seed=2, overrides=noisy)
    fresh.step(200)
    assert np.array_equal(fresh.positions, seed2)


def test_set_leader_velocity_drives_the_leader(sim: Simulation):
    sim.set_leader_velocity((0.0, 1.0))
    sim.step(300)
    v = sim.leader_velocity
    assert v[1] > 0.5 and abs(v[0]) < 0.5
    sim.set_leader_velocity(np.array([0, 0]))  # integer arrays are fine
    sim.set_leader_velocity([1.5, -0.5])


def test_set_leader_path(sim: Simulation):
    start = sim.leader_position
    sim.set_leader_path(np.array([[start[0], start[1] + 3.0]]))
    sim.step(400)
    assert sim.leader_position[1] > start[1] + 1.0
    sim.set_leader_path([])  # no path: the leader stays put
    sim.set_leader_path(np.zeros((0, 2)))
    sim.set_leader_path([(1.0, 2.0), (3.0, 4.0)])


@pytest.mark.parametrize("bad", [(1.0, float("nan")), [float("inf"), 0.0], np.array([0.0, -np.inf])])
def test_set_leader_velocity_refuses_non_finite(sim: Simulation, bad):
    with pytest.raises(ValueError, match="finite"):
        sim.set_leader_velocity(bad)


@pytest.mark.parametrize(
    ("bad", "actual"),
    [((1.0, 2.0, 3.0), r"\(3,\)"), ([[1.0, 2.0]], r"\(1, 2\)"), (1.0, r"\(\)")],
)
def test_set_leader_velocity_shape_errors(sim: Simulation, bad, actual):
    with pytest.raises(ValueError, match=r"expected shape \(2,\), got " + actual):
        sim.set_leader_velocity(bad)


@pytest.mark.parametrize("bad", [("a", "b"), np.array([1 + 2j, 0]), [None, 1.0], {"x": 1}])
def test_set_leader_velocity_type_errors(sim: Simulation, bad):
    with pytest.raises(TypeError, match=r"set_leader_velocity: expected"):
        sim.set_leader_velocity(bad)


@pytest.mark.parametrize(
    ("bad", "actual"),
    [([1.0, 2.0], r"\(2,\)"), (np.zeros((3, 3)), r"\(3, 3\)"), (np.zeros((2, 2, 2)), r"\(2, 2, 2\)")],
)
def test_set_leader_path_shape_errors(sim: Simulation, bad, actual):
    with pytest.raises(ValueError, match=r"expected shape \(K, 2\), got " + actual):
        sim.set_leader_path(bad)


def test_set_leader_path_other_errors(sim: Simulation):
    with pytest.raises(ValueError, match="finite.*row 1"):
        sim.set_leader_path([[0.0, 0.0], [np.nan, 1.0]])
    with pytest.raises(ValueError):
        sim.set_leader_path([[0.0, 0.0], [1.0]])  # ragged
    with pytest.raises(TypeError, match="dtype"):
        sim.set_leader_path(np.array([["a", "b"]]))


def test_metrics(sim: Simulation):
    sim.step(100)
    m = sim.metrics()
    # Test 8: no differential robots, one group; every other metric, in the core's order.
    absent = {"heading_rate_rms_radps", "min_intergroup_distance_m"}
    assert absent <= set(formation.METRIC_OPTIONAL) <= set(formation.METRIC_NAMES)
    expected = [n for n in formation.METRIC_NAMES if n not in absent]
    assert len(formation.METRIC_NAMES) == 20 and expected[:3] == ["n_robots", "n_followers", "steps"]
    assert list(m) == expected
    for k in ("n_robots", "n_followers", "steps", "collisions", "obstacle_contacts", "arrived", "trapped"):
        assert type(m[k]) is int, k
    for k in ("sim_time_s", "wall_time_s", "min_pair_distance_m", "formation_error_m", "max_speed_mps"):
        assert type(m[k]) is float, k
    assert (m["n_robots"], m["n_followers"], m["steps"]) == (5, 4, 100)
    assert m["sim_time_s"] == pytest.approx(1.0)
    # Without a goal the goal metrics are absent.
    plain = Simulation.from_file(TEST08, overrides={"leader.path": []})
    text = plain.scenario_toml()
    assert "[goal]" in text  # test08 has one; drop it through a dict
    d = tomllib.loads(text)
    del d["goal"]
    m = Simulation.from_dict(d, base_dir=TEST08.parent).metrics()
    assert "arrived" not in m and "arrived_fraction" not in m


def test_warnings(tiny_world: Path):
    sim = Simulation.from_file(tiny_world)
    assert sim.warnings == []
    d = tomllib.loads(tiny_world.read_text())
    d["team"] = {"leader": [5.0, 5.0], "followers": [[8.0, 5.0], [8.1, 5.0]]}
    sim = Simulation.from_dict(d, base_dir=tiny_world.parent)
    assert len(sim.warnings) == 1 and "overlapping" in sim.warnings[0]
    assert all(isinstance(w, str) for w in sim.warnings)


def test_occupancy_row_zero_is_top(tiny_world: Path):
    sim = Simulation.from_file(tiny_world)
    occ = sim.occupancy()
    assert occ.dtype == np.bool_ and occ.shape == (20, 40)
    expected = np.array([[px == BLACK for px in row] for row in tiny_pixels()])
    assert np.array_equal(occ, expected)
    assert occ[1, 1] and not occ[18, 1]  # the block is in the top-left corner
    assert sim.extent == (0.0, 20.0, 0.0, 10.0)
    # Robots placed by pixels: the leader at pixel (10, 10) → (5.25, 4.75) m.
    assert np.array_equal(sim.leader_position, [5.25, 4.75])


def test_scenario_toml_round_trips(sim: Simulation):
    text = sim.scenario_toml()
    again = Simulation.from_toml(text, base_dir=TEST08.parent)
    assert again.scenario_toml() == text


def test_pair_kernels_are_the_cpus_and_agree():
    # PAIR_KERNELS: what this CPU runs, the widest first, portable last; each runs, avx2 is
    # portable's arithmetic bit for bit, and a kernel the CPU lacks is refused by name.
    kernels = formation.PAIR_KERNELS
    assert kernels[-1] == "portable" and set(kernels) <= {"avx512", "avx2", "portable"}
    runs = {}
    for kernel in ("auto", *kernels):
        s = Simulation.from_file(TEST08, overrides={"sim.kernel": kernel, "sim.stop_when_arrived": False})
        s.step(200)
        runs[kernel] = s.positions
    assert formation.AUTO_KERNEL in kernels
    assert np.array_equal(runs["auto"], runs[formation.AUTO_KERNEL])
    if "avx2" in kernels:
        assert np.array_equal(runs["avx2"], runs["portable"])
    for lacking in {"avx512", "avx2"} - set(kernels):
        with pytest.raises(formation.ScenarioError, match="sim.kernel") as e:
            Simulation.from_file(TEST08, overrides={"sim.kernel": lacking})
        assert e.value.key == "sim.kernel"
        print(f"this CPU lacks {lacking}: {e.value}")
