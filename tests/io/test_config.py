"""YAML -> frozen dataclasses: every bad file is one ConfigError line naming the problem."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import pytest

from visnav_cli.errors import ConfigError, VisnavWarning
from visnav_cli.io.config import (
    build,
    check_dotted_key,
    load,
    parse_value,
    read_yaml,
    resolve_preset,
    to_plain,
    with_dotted,
)


@dataclass(frozen=True)
class Inner:
    gain: float = 1.0
    mode: Literal["a", "b"] = "a"


@dataclass(frozen=True)
class Outer:
    name: str
    count: int
    ratio: float = 0.5
    enabled: bool = True
    point: tuple[float, float] = (0.0, 0.0)
    values: tuple[float, ...] = ()
    inner: Inner = Inner()
    items: tuple[Inner, ...] = ()
    ranges: dict[str, tuple[float, float]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.count < 0:
            raise ConfigError(f"count must be >= 0, got {self.count}")


def test_build_converts_nested_values():
    data = {
        "name": "x",
        "count": 2,
        "ratio": 1,
        "point": [1, 2],
        "values": [1, 2.5],
        "inner": {"mode": "b"},
        "items": [{"gain": 2}],
        "ranges": {"a.b": [0, 1]},
    }
    outer = build(Outer, data, "f.yaml")
    assert outer == Outer(
        "x", 2, 1.0, True, (1.0, 2.0), (1.0, 2.5), Inner(1.0, "b"), (Inner(2.0),), {"a.b": (0.0, 1.0)}
    )
    assert isinstance(outer.ratio, float)
    assert build(Outer, to_plain(outer), "round-trip") == outer


@pytest.mark.parametrize(
    "data, message",
    [
        ({"name": "x", "count": 1, "colour": 3}, r"f.yaml: unknown key 'colour'"),
        ({"name": "x"}, r"missing required key 'count'"),
        ({"name": "x", "count": "two"}, r"f.yaml.count: expected an integer, got str"),
        ({"name": "x", "count": True}, r"f.yaml.count: expected an integer"),
        ({"name": "x", "count": 1, "ratio": "high"}, r"f.yaml.ratio: expected a number"),
        ({"name": 3, "count": 1}, r"f.yaml.name: expected a string"),
        ({"name": "x", "count": 1, "enabled": "yes"}, r"f.yaml.enabled: expected true or false"),
        ({"name": "x", "count": 1, "point": [1]}, r"f.yaml.point: expected a list of 2 values"),
        ({"name": "x", "count": 1, "values": 3}, r"f.yaml.values: expected a list"),
        ({"name": "x", "count": 1, "inner": {"mode": "c"}}, r"f.yaml.inner.mode: must be one of a, b"),
        ({"name": "x", "count": 1, "items": [{"gain": "g"}]}, r"f.yaml.items\[0\].gain: expected a number"),
        ({"name": "x", "count": -1}, r"f.yaml: count must be >= 0"),
        ({"name": "x", "count": 1, "ranges": [1]}, r"f.yaml.ranges: expected a mapping, got list"),
        ({"name": "x", "count": 1, "ranges": {"a": [1]}}, r"f.yaml.ranges.a: expected a list of 2 values"),
        ({"name": "x", "count": 1, "ranges": {3: [1, 2]}}, r"f.yaml.ranges: expected a string, got int"),
        ([1, 2], r"f.yaml: expected a mapping, got list"),
    ],
)
def test_build_names_the_bad_key(data, message):
    with pytest.raises(ConfigError, match=message):
        build(Outer, data, "f.yaml")


def test_read_yaml_errors(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        read_yaml(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError, match="is a directory"):
        read_yaml(tmp_path)
    (tmp_path / "empty.yaml").write_text("")
    with pytest.raises(ConfigError, match="file is empty"):
        read_yaml(tmp_path / "empty.yaml")
    (tmp_path / "bad.yaml").write_text("a: [1, 2\nb: 3\n")
    with pytest.raises(ConfigError, match=r"invalid YAML at line \d+, column \d+"):
        read_yaml(tmp_path / "bad.yaml")
    (tmp_path / "twice.yaml").write_text("a: {b: 1, b: 2}\n")
    with pytest.raises(ConfigError, match=r"twice.yaml: invalid YAML at line 1, column 11: duplicate key 'b'"):
        read_yaml(tmp_path / "twice.yaml")
    (tmp_path / "binary.yaml").write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ConfigError, match="not UTF-8"):
        read_yaml(tmp_path / "binary.yaml")


def test_load_reads_a_file(tmp_path):
    (tmp_path / "o.yaml").write_text("name: n\ncount: 3\n")
    assert load(Outer, tmp_path / "o.yaml") == Outer("n", 3)


def test_resolve_preset():
    assert resolve_preset("paper-sim", "cameras").name == "paper-sim.yaml"
    with pytest.raises(ConfigError, match=r"no camera file or preset named 'nonesuch' \(presets: .*paper-sim"):
        resolve_preset("nonesuch", "cameras")


def test_resolve_preset_finds_a_sub_folder_preset_and_lets_a_file_win(tmp_path, monkeypatch):
    assert resolve_preset("faults/images-blur-5", "scenarios").name == "images-blur-5.yaml"
    monkeypatch.chdir(tmp_path)
    (tmp_path / "paper-sim").write_text("mine")
    with pytest.warns(VisnavWarning, match="paper-sim is a file here, used instead of the bundled camera preset"):
        assert resolve_preset("paper-sim", "cameras") == Path("paper-sim")
    assert (
        resolve_preset(tmp_path / "other.yaml", "cameras") == tmp_path / "other.yaml"
    )  # reading it says it is missing


@dataclass(frozen=True)
class WithOptional:
    inner: Inner | None = None
    other: Inner = Inner()


def test_a_dotted_key_reaches_into_nested_and_optional_sections():
    for key in ("name", "inner.gain", "point"):
        check_dotted_key(Outer, key, "thing")
    check_dotted_key(WithOptional, "inner.mode", "thing")  # through Inner | None
    with pytest.raises(
        ConfigError, match=r"unknown thing key 'inner.gian': section 'inner' has no key 'gian' \(its keys: gain, mode\)"
    ):
        check_dotted_key(Outer, "inner.gian", "thing")
    with pytest.raises(ConfigError, match="unknown thing key 'size': a thing has no key 'size'"):
        check_dotted_key(Outer, "size", "thing")
    with pytest.raises(ConfigError, match="'ratio' is a value, not a section"):
        check_dotted_key(Outer, "ratio.x", "thing")


def test_with_dotted_sets_a_copy_and_creates_the_sections():
    data = {"name": "x", "count": 1, "inner": {"gain": 2.0}}
    changed = with_dotted(with_dotted(data, "inner.mode", "b"), "count", 3)
    assert changed == {"name": "x", "count": 3, "inner": {"gain": 2.0, "mode": "b"}}
    assert data == {"name": "x", "count": 1, "inner": {"gain": 2.0}}  # not changed in place
    assert build(Outer, changed, "t").inner == Inner(2.0, "b")
    assert with_dotted({"inner": None}, "inner.gain", 3.0) == {"inner": {"gain": 3.0}}


def test_parse_value_reads_one_yaml_value():
    assert [parse_value(t, "v") for t in ("-1", "0.5", "rt+", "[0.1, 5]", "true")] == [-1, 0.5, "rt+", [0.1, 5], True]
    with pytest.raises(ConfigError, match="v: empty value"):
        parse_value(" ", "v")
