"""Resolve ROS 2 ``.msg`` definitions into the concatenated schema text MCAP bags carry.

rosbag2 stores, per message type, the ``ros2msg`` text of the type followed by the text of
every type it depends on (recursively, each once, depth first in sorted order)::

    <text of pkg/msg/Type>
    ================================================================================
    MSG: dep_pkg/Dep
    <text of dep_pkg/msg/Dep>
    ...

Files are looked up, in this order, in ``<prefix>/share/<pkg>/msg/<Type>.msg`` for every
prefix of ``AMENT_PREFIX_PATH``, in the share directory ``ament_index_python`` reports, in the
``share/`` folder of the running Python environment (ROS wheels install there), and finally in
the built-in definitions of this module (``can_msgs/msg/Frame``, which is not installed here).
No ROS import is needed.
"""

from __future__ import annotations

import functools
import os
import re
import sys
from pathlib import Path
from typing import Iterable, Sequence

__all__ = [
    "BUILTIN_DEFINITIONS",
    "MessageDefinitionError",
    "clear_cache",
    "encode_message",
    "message_definition",
    "normalize_type_name",
    "search_roots",
]

SEPARATOR = "=" * 80

BUILTIN_DEFINITIONS: dict[str, str] = {
    # Layout of ros-industrial's can_msgs (ros2 branch of ros_canopen).
    "can_msgs/msg/Frame": (
        "std_msgs/Header header\n"
        "uint32 id\n"
        "bool is_rtr\n"
        "bool is_extended\n"
        "bool is_error\n"
        "uint8 dlc\n"
        "uint8[8] data\n"
    ),
}

PRIMITIVE_TYPES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})

_IDENT = r"[A-Za-z][A-Za-z0-9_]*"
_TYPE_RE = re.compile(rf"^({_IDENT})/(?:msg/)?({_IDENT})$")
_FIELD_TYPE_RE = re.compile(
    rf"^(?P<base>(?:{_IDENT}/)?{_IDENT})"  # pkg/Type or Type (rosidl allows no pkg/msg/Type)
    r"(?:<=\d+)?"                                   # bounded string
    r"(?:\[(?:<=)?\d*\])?$"                         # [], [N], [<=N]
)


class MessageDefinitionError(ValueError):
    """A message type name is malformed or its definition cannot be found or parsed."""


def normalize_type_name(type_name: str) -> str:
    """Return `type_name` as ``pkg/msg/Name``.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Name`` or ``pkg/Name``.

    Returns
    -------
    str

    Raises
    ------
    MessageDefinitionError
        If the name is not of that form.
    """
    if not isinstance(type_name, str):
        raise MessageDefinitionError(f"type name must be a string, got {type_name!r}")
    match = _TYPE_RE.match(type_name.strip())
    if match is None:
        raise MessageDefinitionError(
            f"bad message type name {type_name!r}: expected 'pkg/msg/Name' or 'pkg/Name'"
        )
    return f"{match.group(1)}/msg/{match.group(2)}"


def search_roots(extra: Iterable[str | os.PathLike] = ()) -> tuple[str, ...]:
    """Return the share directories searched for ``<pkg>/msg/<Name>.msg``, in order.

    Parameters
    ----------
    extra : iterable of path-like
        Share directories searched first.

    Returns
    -------
    tuple of str
    """
    roots: list[str] = [str(Path(p)) for p in extra]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            roots.append(str(Path(prefix) / "share"))
    for prefix in (sys.prefix, sys.exec_prefix, sys.base_prefix):
        roots.append(str(Path(prefix) / "share"))
    return tuple(dict.fromkeys(roots))  # de-duplicate, keep order


def _ament_share(package: str) -> Path | None:
    try:
        from ament_index_python.packages import get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(package))
    except (LookupError, ValueError, OSError):
        return None


@functools.lru_cache(maxsize=512)
def _load_text(type_name: str, roots: tuple[str, ...]) -> str:
    pkg, _, name = type_name.split("/")
    candidates = [Path(root) / pkg / "msg" / f"{name}.msg" for root in roots]
    share = _ament_share(pkg)  # normally one of the AMENT_PREFIX_PATH roots already
    if share is not None:
        candidates.append(share / "msg" / f"{name}.msg")
    for path in candidates:
        try:
            return path.read_text(encoding="utf-8")
        except FileNotFoundError:
            continue
        except (OSError, UnicodeDecodeError) as exc:
            raise MessageDefinitionError(f"cannot read {path}: {exc}") from exc
    if type_name in BUILTIN_DEFINITIONS:
        return BUILTIN_DEFINITIONS[type_name]
    raise MessageDefinitionError(
        f"no definition for {type_name}: {pkg}/msg/{name}.msg not found under "
        + ", ".join(roots)
    )


def _dependencies(type_name: str, text: str) -> list[str]:
    """Return the non-primitive field types of `text` as sorted ``pkg/Name`` strings."""
    package = type_name.split("/")[0]
    deps: set[str] = set()
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        token = line.split()[0]
        match = _FIELD_TYPE_RE.match(token)
        if match is None or len(line.split(None, 1)) < 2:
            raise MessageDefinitionError(
                f"{type_name} line {lineno}: cannot parse field {raw.strip()!r}"
            )
        base = match.group("base")
        if base in PRIMITIVE_TYPES:
            continue
        deps.add(base if "/" in base else f"{package}/{base}")  # bare name: same package
    return sorted(deps)


@functools.lru_cache(maxsize=256)
def _full_definition(type_name: str, roots: tuple[str, ...]) -> str:
    pkg, _, short = type_name.split("/")
    seen: set[str] = {f"{pkg}/{short}"}  # a dependency cycle back to the root ends here

    def append(name: str) -> str:
        text = _load_text(name, roots)
        result = text
        for dep in _dependencies(name, text):
            if dep in seen:
                continue
            seen.add(dep)
            result += "\n" + SEPARATOR + "\nMSG: " + dep + "\n" + append(normalize_type_name(dep))
        return result

    return append(type_name)


def message_definition(type_name: str, *, search_paths: Sequence[str | os.PathLike] = ()) -> str:
    """Return the concatenated ``ros2msg`` schema text of `type_name`, as rosbag2 writes it.

    Parameters
    ----------
    type_name : str
        ``pkg/msg/Name`` (or ``pkg/Name``), e.g. ``'sensor_msgs/msg/JointState'``.
    search_paths : sequence of path-like
        Extra share directories searched before the default ones (see :func:`search_roots`).

    Returns
    -------
    str
        The main definition, then for each dependency a line of 80 ``=``, a line
        ``MSG: pkg/Name`` and its definition. Results are cached per search path set.

    Raises
    ------
    MessageDefinitionError
        If a type name is malformed or a definition (or a dependency's) is not found.
    """
    return _full_definition(normalize_type_name(type_name), search_roots(search_paths))


@functools.lru_cache(maxsize=None)
def _encoder(type_name: str):
    from mcap_ros2._dynamic import serialize_dynamic
    return serialize_dynamic(type_name, message_definition(type_name))[type_name]


def encode_message(type_name: str, value: dict) -> bytes:
    """Return the CDR of `value` (the message's fields as a dict, nested types as dicts) as
    rclpy would serialise a `type_name`, without rclpy (mcap_ros2's encoder for the schema
    `message_definition` gives; one encoder per type, cached)."""
    return _encoder(normalize_type_name(type_name))(value)


def clear_cache() -> None:
    """Forget cached definitions and encoders (after installing packages at run time)."""
    _load_text.cache_clear()
    _full_definition.cache_clear()
    _encoder.cache_clear()
