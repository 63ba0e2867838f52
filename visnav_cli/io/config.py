"""YAML files -> frozen dataclasses, read once with ``yaml.safe_load``.

:func:`read_yaml` turns every way a file can be unusable into a one-line
:class:`~visnav_cli.errors.ConfigError`; :func:`build` checks keys and types against the
dataclass's annotations and names the offending key in its message.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import math
import types
import typing
import warnings
from collections.abc import Hashable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar, cast

import yaml

from visnav_cli.errors import ConfigError, VisnavError, VisnavWarning

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

#: A dataclass type built from YAML.
T = TypeVar("T", bound="DataclassInstance")

#: Repository root of a source checkout (where ``configs/`` lives).
REPO_ROOT = Path(__file__).resolve().parents[2]

#: The kinds of bundled preset, each a folder of YAML files.
PRESET_KINDS = ("cameras", "worlds", "paths", "scenarios")


def read_text(path: Path, what: str = "file") -> str:
    """Read a text file, mapping missing/directory/unreadable/binary to ConfigError."""
    path = Path(path)
    if not path.exists():
        raise ConfigError(f"{what} not found: {path}")
    if path.is_dir():
        raise ConfigError(f"{what} is a directory, expected a file: {path}")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{what} is not UTF-8 text: {path}") from None
    except OSError as e:
        raise ConfigError(f"cannot read {what} {path}: {e.strerror}") from None


class UniqueKeyLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` that rejects a key given twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if isinstance(key, Hashable):
                if key in seen:
                    raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
                seen.add(key)
        return super().construct_mapping(node, deep)


def parse_yaml(text: str, source: str, loader: type[yaml.SafeLoader] = UniqueKeyLoader) -> Any:
    """``yaml.safe_load`` (or ``loader``) with syntax errors and duplicate keys reported as one
    line naming the position."""
    try:
        data = yaml.load(text, Loader=loader)
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"{source}: invalid YAML{where}: {e.problem}") from None
    except yaml.YAMLError as e:  # e.g. a control character: its text spans lines
        raise ConfigError(f"{source}: invalid YAML: {' '.join(str(e).split())}") from None
    if data is None:
        raise ConfigError(f"{source}: file is empty")
    return data


def read_yaml(path: Path, what: str = "file") -> Any:
    """Read and parse a YAML file; every failure is a one-line ConfigError."""
    return parse_yaml(read_text(path, what), str(path))


def presets_dir(kind: str) -> Path:
    """The folder of bundled presets of ``kind``: the package data ``visnav_cli.presets`` (the
    source tree's ``configs/``, which an installed wheel carries as that package). In a source
    tree ``visnav_cli/presets`` is a link to ``configs/``: the folder named is the link's target."""
    try:
        root = importlib.resources.files("visnav_cli.presets")
    except ModuleNotFoundError:  # a source tree whose link was not checked out as one
        return REPO_ROOT / "configs" / kind
    return Path(str(root / kind)).resolve()


def preset_names(kind: str) -> list[str]:
    """The names of the bundled presets of ``kind`` (``faults/images-blur`` for a sub-folder's)."""
    folder = presets_dir(kind)
    return sorted(p.relative_to(folder).with_suffix("").as_posix() for p in folder.rglob("*.yaml"))


def resolve_preset(name_or_path: str | Path, kind: str) -> Path:
    """The file ``name_or_path`` when it exists (a file always wins), else the bundled preset of
    that name (``paper-loop``, ``faults/images-blur``). A bare name that is both a file in the
    working folder and a preset resolves to the file, with a :class:`VisnavWarning`."""
    path = Path(name_or_path)
    if path.is_absolute() or path.suffix in (".yaml", ".yml"):
        return path  # a file's name: reading it reports a missing file
    preset = presets_dir(kind) / f"{name_or_path}.yaml"
    if path.exists():
        if preset.is_file():
            warnings.warn(
                f"{name_or_path!s} is a file here, used instead of the bundled {kind[:-1]} preset of that name",
                VisnavWarning,
                stacklevel=2,
            )
        return path
    if not preset.is_file():
        names = preset_names(kind)
        hint = f" (presets: {', '.join(names)})" if names else ""
        raise ConfigError(f"no {kind[:-1]} file or preset named {str(name_or_path)!r}{hint}")
    return preset


def _type_name(tp: Any) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def _convert(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return _convert(value, arg, where)
            except ConfigError as e:
                errors.append(str(e))
        raise ConfigError(errors[0] if len(errors) == 1 else f"{where}: unexpected value {value!r}")
    if typing.get_origin(tp) is typing.Literal:
        if value not in args:
            raise ConfigError(f"{where}: must be one of {', '.join(map(str, args))}, got {value!r}")
        return value
    if dataclasses.is_dataclass(tp):  # tp is an annotation: a dataclass type, not an instance
        return build(cast("type[DataclassInstance]", tp), value, where)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{where}: expected a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{where}[{i}]") for i, v in enumerate(value))
        if len(value) != len(args):
            raise ConfigError(f"{where}: expected a list of {len(args)} values, got {len(value)}")
        return tuple(_convert(v, a, f"{where}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(f"{where}: expected a mapping, got {type(value).__name__}")
        return {_convert(k, args[0], where): _convert(v, args[1], f"{where}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where}: expected a number, got {type(value).__name__} {value!r}")
        if not math.isfinite(value):  # YAML's .inf and .nan: no setting means them
            raise ConfigError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {type(value).__name__} {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {type(value).__name__} {value!r}")
        return value
    raise TypeError(f"unsupported annotation {_type_name(tp)} at {where}")  # a bug, not bad input


def build(cls: type[T], data: Any, where: str) -> T:
    """Build the frozen dataclass ``cls`` from a YAML mapping.

    Unknown keys, missing required keys and wrong types raise ConfigError naming
    ``where.key``; range checks in the dataclass's ``__post_init__`` (raising any
    VisnavError or ValueError) are re-raised with the location.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(map(str, data)) - set(fields))
    if unknown:
        raise ConfigError(f"{where}: unknown key {unknown[0]!r} (expected one of: {', '.join(fields)})")
    kwargs = {}
    for name, field in fields.items():
        if name in data:
            kwargs[name] = _convert(data[name], hints[name], f"{where}.{name}")
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{where}: missing required key {name!r}")
    try:
        return cls(**kwargs)
    except ConfigError as e:
        raise ConfigError(f"{where}: {e}") from None
    except (VisnavError, ValueError) as e:
        raise ConfigError(f"{where}: {e}") from None


def load(cls: type[T], path: Path, what: str = "file") -> T:
    """Read ``path`` and build ``cls`` from it (the whole file is one mapping)."""
    return build(cls, read_yaml(path, what), str(path))


def load_preset(cls: type[T], name_or_path: str | Path, kind: str) -> tuple[T, str]:
    """Load a file or a preset of ``configs/<kind>/``; returns the dataclass and the file's text
    (kept so that logs can carry their inputs as attachments)."""
    path = resolve_preset(name_or_path, kind)
    text = read_text(path, f"{kind[:-1]} file")
    return build(cls, parse_yaml(text, str(path)), str(path)), text


def to_plain(obj: Any) -> Any:
    """A dataclass tree as plain lists/dicts, ready for ``yaml.safe_dump``."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_plain(v) for v in obj]
    return obj


def _dataclass_in(tp: Any) -> type[DataclassInstance] | None:
    """The dataclass ``tp`` is, or the one an optional ``tp`` holds; None for any other type."""
    candidates = typing.get_args(tp) if typing.get_origin(tp) in (typing.Union, types.UnionType) else (tp,)
    found = [c for c in candidates if isinstance(c, type) and dataclasses.is_dataclass(c)]
    return found[0] if len(found) == 1 else None


def check_dotted_key(cls: type[DataclassInstance], dotted: str, what: str) -> None:
    """ConfigError unless ``dotted`` (``profile.d_min``, ``replay.controller.kind``) names a key of
    a ``cls`` file, through its nested sections; the message names the first unknown part and
    the keys its section has (``what`` names the file kind)."""
    tp: Any = cls
    parts = dotted.split(".")
    for i, part in enumerate(parts):
        section = ".".join(parts[:i])
        inner = _dataclass_in(tp)
        if inner is None:
            raise ConfigError(f"unknown {what} key {dotted!r}: {section!r} is a value, not a section")
        names = [f.name for f in dataclasses.fields(inner) if f.init]
        if part not in names:
            where = f"section {section!r}" if section else f"a {what}"
            raise ConfigError(
                f"unknown {what} key {dotted!r}: {where} has no key {part!r} (its keys: {', '.join(names)})"
            )
        tp = typing.get_type_hints(inner)[part]


def with_dotted(data: Mapping[str, Any], dotted: str, value: Any) -> dict[str, Any]:
    """A copy of the YAML mapping ``data`` with the key ``dotted`` set to ``value`` (the sections
    on the way created, or copied where they are mappings)."""
    head, _, rest = dotted.partition(".")
    out = dict(data)
    if not rest:
        out[head] = value
    else:
        inner = data.get(head)
        out[head] = with_dotted(inner if isinstance(inner, Mapping) else {}, rest, value)
    return out


def parse_value(text: str, source: str) -> Any:
    """One YAML value given on the command line (``0.8``, ``rt+``, ``[0.1, 5]``); ConfigError when
    it is empty or not YAML."""
    if not text.strip():
        raise ConfigError(f"{source}: empty value")
    return parse_yaml(text, source)
