"""The exception tree, and which error each kind of bad input raises."""

from __future__ import annotations

import errno
import tomllib
from pathlib import Path

import pytest

import formation
from formation import FormationError, ScenarioError, Simulation, WorldError
from formation.png import write_png

from conftest import TEST08, tiny_pixels


def test_tree():
    assert issubclass(FormationError, Exception)
    for cls in (ScenarioError, WorldError):
        assert issubclass(cls, FormationError)
        assert issubclass(cls, ValueError)
        assert cls.__module__ == "formation"
    assert not issubclass(ScenarioError, WorldError)
    assert formation._formation.ScenarioError is ScenarioError


def test_unknown_key_names_key_and_line(tiny_world: Path):
    # An UnknownKeyError (a ScenarioError) whose `key` is the dotted key.
    assert issubclass(formation.UnknownKeyError, ScenarioError)
    text = tiny_world.read_text() + "\n[robots]\nradiuss = 1.0\n"
    with pytest.raises(formation.UnknownKeyError, match=r"<string>:\d+:.*radiuss") as e:
        Simulation.from_toml(text, base_dir=tiny_world.parent)
    assert (e.value.key, e.value.line) == ("robots.radiuss", text.count("\n") - 0)
    bad = tiny_world.with_name("bad.toml")
    bad.write_text(text)
    with pytest.raises(formation.UnknownKeyError, match=r"bad\.toml:\d+:.*radiuss") as e:
        Simulation.from_file(bad)
    assert e.value.key == "robots.radiuss" and e.value.path == str(bad)
    with pytest.raises(formation.UnknownKeyError, match="wrld") as e:
        Simulation.from_dict({"world": {"map": "tiny.png"}, "wrld": {}}, base_dir=tiny_world.parent)
    assert e.value.key == "wrld"
    with pytest.raises(formation.UnknownKeyError, match="xii") as e:
        Simulation.from_file(TEST08, overrides={"links.vehicle.xii": 0.4})
    assert e.value.key == "links.vehicle.xii"
    with pytest.raises(ScenarioError) as e:
        Simulation.from_file(TEST08, overrides={"robots.radius": -1.0})
    assert not isinstance(e.value, formation.UnknownKeyError) and e.value.key == "robots.radius"


def test_syntax_error():
    with pytest.raises(ScenarioError, match=r"<string>:2"):
        Simulation.from_toml('[world]\nmap = "a.png\n')


def test_missing_world_table():
    with pytest.raises(ScenarioError, match="world"):
        Simulation.from_dict({"robots": {"radius": 0.3}})


def test_negative_radius(tiny_world: Path):
    with pytest.raises(ScenarioError, match=r"robots\.radius.*> 0"):
        Simulation.from_file(tiny_world, overrides={"robots.radius": -0.25})
    d = tomllib.loads(tiny_world.read_text())
    d["robots"] = {"radius": -1}
    with pytest.raises(ScenarioError, match=r"robots\.radius"):
        Simulation.from_dict(d, base_dir=tiny_world.parent)


def test_invalid_value_is_value_error(tiny_world: Path):
    with pytest.raises(ValueError, match=r"links\.vehicle\.d1"):
        Simulation.from_file(tiny_world, overrides={"links.vehicle.d1": 1.0})  # d1 <= d0


def test_bad_override_key():
    with pytest.raises(ScenarioError, match="empty key segment"):
        Simulation.from_file(TEST08, overrides={"links..xi": 0.4})
    with pytest.raises(TypeError, match="override keys"):
        Simulation.from_file(TEST08, overrides={3: 0.4})  # type: ignore[dict-item]


def test_missing_scenario_file(tmp_path: Path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(FileNotFoundError) as info:
        Simulation.from_file(missing)
    assert info.value.errno == errno.ENOENT
    assert info.value.filename == str(missing)
    assert not isinstance(info.value, FormationError)


def test_missing_map_file(tiny_world: Path):
    (tiny_world.parent / "tiny.png").unlink()
    with pytest.raises(FileNotFoundError) as info:
        Simulation.from_file(tiny_world)
    assert info.value.filename == str(tiny_world.parent / "tiny.png")
    assert info.value.key == "world.map"
    with pytest.raises(FileNotFoundError):
        Simulation.from_toml(tiny_world.read_text(), base_dir=tiny_world.parent)


def test_scenario_is_a_directory(tmp_path: Path):
    with pytest.raises(IsADirectoryError):
        Simulation.from_file(tmp_path)


def test_files_that_are_not_text_are_content_errors(tmp_path: Path, tiny_world: Path):
    # The system read the bytes; what is wrong is the file's content, not an OSError.
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b'[world]\nmap = "a.png"\n# \xe9\n')
    with pytest.raises(ScenarioError, match=r"latin1\.toml.*not UTF-8 text") as info:
        Simulation.from_file(bad)
    assert not isinstance(info.value, OSError)
    for name, text, message in [
        ("grid.map", b"type octile\nheight 1\nwidth 2\nmap\n.\xe9\n", "non-ASCII"),
        ("room.yaml", b"image: a.pgm\nresolution: 0.1\n# \xe9\n", "not valid UTF-8"),
    ]:
        (tmp_path / name).write_bytes(text)
        with pytest.raises(WorldError, match=rf"{name}.*{message}") as info:
            Simulation.from_toml(f'[world]\nmap = "{name}"\n', base_dir=tmp_path)
        assert not isinstance(info.value, OSError)


def test_containers_that_hold_themselves_are_refused(tiny_world: Path):
    # Without a bound on the nesting these overflow the native stack (a crash, no traceback).
    d: dict = {"world": {"map": "tiny.png"}}
    d["sim"] = d
    with pytest.raises(ScenarioError, match=r"^<dict>: sim\.sim\.sim.*: nested more than 32 deep") as info:
        Simulation.from_dict(d, base_dir=tiny_world.parent)
    assert info.value.key.startswith("sim.sim.sim."), info.value.key
    loop: list = []
    loop.append(loop)
    with pytest.raises(ScenarioError, match=r"^overrides: leader\.path\[0\]\[0\].*nested more than 32 deep"):
        Simulation.from_file(tiny_world, overrides={"leader.path": loop})
    deep: dict = {}
    for _ in range(10_000):
        deep = {"a": deep}
    with pytest.raises(ScenarioError, match="nested more than 32 deep"):
        Simulation.from_dict({"world": {"map": "tiny.png"}, "sim": deep}, base_dir=tiny_world.parent)


def test_integers_beyond_64_bits_name_their_key(tiny_world: Path):
    for value, shown in [
        (2**63, "9223372036854775808"),
        (-(2**63) - 1, "-9223372036854775809"),
        (10**400, "of 1329 bits"),
        (10**5000, "of 16610 bits"),
    ]:
        with pytest.raises(ScenarioError, match=rf"^overrides: sim\.seed: integer {shown} does not fit") as info:
            Simulation.from_file(tiny_world, overrides={"sim.seed": value})
        assert info.value.key == "sim.seed"
        with pytest.raises(ScenarioError, match=rf"^<dict>: sim\.steps: integer {shown} does not fit") as info:
            d = {"world": {"map": "tiny.png"}, "sim": {"steps": value}}
            Simulation.from_dict(d, base_dir=tiny_world.parent)
        assert info.value.key == "sim.steps"
    # The largest that fits goes through to the scenario's own check.
    Simulation.from_file(tiny_world, overrides={"sim.seed": 2**63 - 1})


def test_control_bytes_in_messages_are_escaped(tiny_world: Path):
    with pytest.raises(ScenarioError) as info:
        Simulation.from_file(tiny_world, overrides={"sim.kernel": "fa\x1bst\x07"})
    message = str(info.value)
    assert "\\u{1b}" in message and not any(c < " " for c in message), repr(message)


def test_bad_pixel_colour(tiny_world: Path):
    px = tiny_pixels()
    px[7][33] = (10, 20, 200)
    write_png(tiny_world.parent / "tiny.png", px)
    with pytest.raises(WorldError, match=r"tiny\.png: pixel \(33, 7\).*colour \(10, 20, 200\)"):
        Simulation.from_file(tiny_world)


def test_robot_on_obstacle(tiny_world: Path):
    px = tiny_pixels()
    px[10][11] = (0, 0, 0)  # right beside the leader: 0.25 m from its centre
    write_png(tiny_world.parent / "tiny.png", px)
    with pytest.raises(WorldError, match=r"pixel \(10, 10\).*leader.*overlaps"):
        Simulation.from_file(tiny_world, overrides={"robots.radius": 0.3})


def test_not_an_image(tiny_world: Path):
    (tiny_world.parent / "tiny.png").write_bytes(b"not a png")
    with pytest.raises(WorldError, match="not a readable image"):
        Simulation.from_file(tiny_world)


def test_errors_are_catchable_as_formation_error(tiny_world: Path):
    with pytest.raises(FormationError):
        Simulation.from_file(tiny_world, overrides={"robots.radius": 0.0})


def test_errors_carry_key_path_line_and_pixel(tiny_world: Path):
    bad = tiny_world.with_name("fields.toml")
    bad.write_text(tiny_world.read_text() + "\n[robots]\nradiuss = 1.0\n")
    with pytest.raises(ScenarioError) as info:
        Simulation.from_file(bad)
    e = info.value
    assert (e.key, e.path, e.pixel) == ("robots.radiuss", str(bad), None)
    assert e.line == bad.read_text().splitlines().index("radiuss = 1.0") + 1
    with pytest.raises(ScenarioError) as info:
        Simulation.from_file(tiny_world, overrides={"robots.radius": -0.25})
    assert (info.value.key, info.value.path, info.value.line) == ("robots.radius", str(tiny_world), None)
    px = tiny_pixels()
    px[7][33] = (10, 20, 200)
    write_png(tiny_world.parent / "tiny.png", px)
    with pytest.raises(WorldError) as info:
        Simulation.from_file(tiny_world)
    assert info.value.pixel == (33, 7) and info.value.path.endswith("tiny.png")
