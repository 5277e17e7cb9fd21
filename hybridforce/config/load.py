"""Reading and writing input files: the only module that reads YAML.

A file is read with caps on its size and on its YAML nodes
(:data:`MAX_YAML_BYTES`, :data:`MAX_YAML_NODES`), parsed by a bounded safe
loader that keeps every key's line number, and checked once, where the input
enters (:mod:`hybridforce.config.checks`); numerics downstream trust the
resulting :class:`~hybridforce.config.model.Config`. The way back,
:func:`config_to_mapping` and :func:`dump_config_yaml`, writes a file that
loads to the same values.

Units are the paper's: mm, s, N; mass in N s^2/mm (1 kg = 0.001).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from hybridforce.config.checks import check_config, yaml_flow
from hybridforce.config.model import Config, default_config
from hybridforce.config.schema import LAW_KEYS, OVERRIDES, RANGE_KEYS, SECTIONS
from hybridforce.errors import ConfigError, Problem

__all__ = [
    "MAX_YAML_BYTES",
    "MAX_YAML_NODES",
    "config_from_mapping",
    "config_to_mapping",
    "dump_config_yaml",
    "key_lines",
    "load_config",
    "read_bytes",
    "read_yaml",
]

_HEADER = (
    "hybridforce configuration (Carloni et al., hybrid position/force control).",
    "Units: mm, s, N; mass N s^2/mm. Controller keys left out are synthesised (Section V).",
)


# --------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------


def load_config(path: str | os.PathLike[str] | None, raw: bytes | None = None) -> Config:
    """Read and check a YAML input file.

    Every problem in the file is collected before anything is raised, so one
    run reports them all, each with its 1-based line number where known.

    Parameters
    ----------
    path : str, os.PathLike or None
        The YAML file. ``None`` gives :func:`default_config`, the paper's worked
        example (Section VII).
    raw : bytes, optional
        The file's bytes, already read (:func:`read_bytes`): parsed instead of
        reading ``path`` again, which names them in messages. A command that
        reads stdin, or hashes what it read, reads each input once this way.

    Returns
    -------
    Config
        The checked configuration; ``source`` is ``path`` as given and
        ``given`` holds the dotted keys the file set.

    Raises
    ------
    ConfigError
        If the file is missing, unreadable, not UTF-8, not valid YAML or has any
        bad key or value; ``ConfigError.problems`` lists every one of them.

    See Also
    --------
    config_from_mapping : the same checks on an already-parsed mapping.

    Examples
    --------
    >>> cfg = load_config("configs/paper_example.yaml")  # doctest: +SKIP
    >>> cfg.environment.k_c  # doctest: +SKIP
    10.0
    """
    if path is None:
        return default_config()
    source = os.fsdecode(path)
    node, data = read_yaml(source, raw)
    if node is None:
        raise ConfigError(
            Problem(source, "", "a mapping with 'environment' and 'setpoint'", "an empty file")
        )
    problems: list[Problem] = []
    lines = key_lines(node, source, problems)
    return check_config(data, source, lines, problems)


def config_from_mapping(data: Mapping[str, Any], source: str = "<mapping>") -> Config:
    """Check an already-parsed mapping and build a :class:`Config` from it.

    Applies exactly the checks of :func:`load_config`; problems carry no line
    numbers.

    Parameters
    ----------
    data : Mapping
        ``{"environment": {...}, "setpoint": {...}, "controller": {...}}``, the
        shape of the YAML file. Ints are taken as floats; bools are not numbers.
    source : str, optional
        Name used in problems and stored as ``Config.source``.

    Returns
    -------
    Config

    Raises
    ------
    ConfigError
        With every problem found.
    """
    return check_config(data, source, {}, [])


def config_to_mapping(cfg: Config, *, only_given: bool = False) -> dict[str, dict[str, Any]]:
    """The inverse of :func:`config_from_mapping`: a plain, YAML-ready mapping.

    Keys whose value is ``None`` are left out, and so is a default-valued key
    that an explicit one overrides (``force_bandwidth`` when ``k_f`` is set,
    ``x1_d_factor`` when ``x1_d`` is, ``gamma1_position``/``gamma2_position``
    when ``gamma1``/``gamma2`` are), so the mapping of a valid config loads
    back to the same values.

    Parameters
    ----------
    cfg : Config
        The configuration to write out.
    only_given : bool, optional
        Keep only the required keys and those in ``cfg.given``, i.e. what the
        file said rather than every default.

    Returns
    -------
    dict
        ``{section: {key: value}}`` with floats, and ``P_f`` as a list of two
        lists. The ``controller`` section is left out when it is empty.
    """
    overridden = {
        fallback for key, fallback, _ in OVERRIDES if getattr(cfg.controller, key) is not None
    }
    if cfg.plant.mass_from is not None:  # the mass is the model's: write where it comes from
        overridden.add("mass")
    out: dict[str, dict[str, Any]] = {}
    for section in SECTIONS:
        values = getattr(cfg, section.name)
        body: dict[str, Any] = {}
        for spec in section.keys:
            value = (
                dict(cfg.controller.law_params).get(spec.name)
                if section.name == "controller" and spec.name in LAW_KEYS
                else getattr(values, spec.name)
            )
            path = f"{section.name}.{spec.name}"
            if path in RANGE_KEYS and getattr(values, f"{spec.name}_range") is not None:
                value = list(
                    getattr(values, f"{spec.name}_range")
                )  # a box: the range, not its mean
            if value is None or (
                section.name in ("controller", "plant") and spec.name in overridden
            ):
                continue
            if hasattr(value, "to_mapping"):
                value = value.to_mapping()
            if only_given and not spec.required and path not in cfg.given:
                continue
            body[spec.name] = [list(row) for row in value] if spec.kind is None else value
        if body or section.required:
            out[section.name] = body
    return out


def dump_config_yaml(cfg_mapping: Mapping[str, Any], header: tuple[str, ...] = _HEADER) -> str:
    """YAML text for a config mapping, with a comment header and unit comments.

    Parameters
    ----------
    cfg_mapping : Mapping
        Typically the output of :func:`config_to_mapping`. Numpy scalars and
        arrays, and tuples, are written as plain numbers and lists.
    header : tuple of str, optional
        Comment lines written first (without the ``#``).

    Returns
    -------
    str
        Text that :func:`load_config` reads back to the same values (floats are
        written with ``repr`` precision).
    """
    docs = {(s.name, k.name): k.doc for s in SECTIONS for k in s.keys}
    out = [f"# {line}".rstrip() for line in header]
    for section, body in cfg_mapping.items():
        if not isinstance(body, Mapping):
            out.append(f"{section}: {yaml_flow(body)}")
            continue
        out.append(f"{section}:" + ("" if body else " {}"))
        entries = [
            (f"  {key}: {yaml_flow(value)}", docs.get((section, key)))
            for key, value in body.items()
        ]
        width = min(max((len(e) for e, _ in entries), default=0), 28)
        out += [f"{entry:<{width}}  # {doc}" if doc else entry for entry, doc in entries]
    return "\n".join(out) + "\n"


# --------------------------------------------------------------------------
# Reading and parsing
# --------------------------------------------------------------------------


MAX_YAML_BYTES = 1 << 20
"""Largest input file read (1 MiB); at most this many bytes plus one are ever read."""
MAX_YAML_NODES = 10_000
"""Most YAML nodes (scalars, lists, mappings) a file may hold, an alias counting at every use."""
_NODES_TEXT = f"at most {MAX_YAML_NODES} YAML values (an alias counts at every use)"


def read_yaml(source: str, raw: bytes | None = None) -> tuple[yaml.Node | None, Any]:
    """Read a YAML file within the caps, and parse it with the bounded safe loader.

    Parameters
    ----------
    source : str
        The file's name.
    raw : bytes, optional
        Its bytes, already read by :func:`read_bytes` (then the file is not read again).

    Returns
    -------
    node : yaml.Node or None
        The composed node tree (for :func:`key_lines`); None for an empty document.
    data : Any
        The constructed document.

    Raises
    ------
    ConfigError
        If the file is missing, unreadable, too large, not UTF-8, not valid
        YAML, or holds too many nodes or a recursive alias.
    """
    if raw is None:
        raw = read_bytes(source)
    return _parse_yaml(_decode(raw, source), source)


def read_bytes(source: str) -> bytes:
    """An input file's bytes, read once, within the size cap, or a ConfigError saying why not.

    At most :data:`MAX_YAML_BYTES` + 1 bytes are read, so a device such as
    ``/dev/zero`` is refused at once; a FIFO without a writer reads as empty.

    Parameters
    ----------
    source : str
        The file's name (``/dev/stdin`` for stdin).

    Returns
    -------
    bytes
        At most :data:`MAX_YAML_BYTES` bytes.

    Raises
    ------
    ConfigError
        If the file is missing, a directory, unreadable or too large.
    """
    if source == "":
        raise ConfigError(Problem("''", "", "a YAML file name", "an empty string"))
    try:
        raw = _read_capped(source, MAX_YAML_BYTES)
    except (FileNotFoundError, NotADirectoryError) as exc:
        raise ConfigError(Problem(source, "", "an existing YAML file", "no such file")) from exc
    except IsADirectoryError as exc:
        raise ConfigError(Problem(source, "", "a YAML file", "a directory")) from exc
    except OSError as exc:
        if Path(source).is_dir():  # Windows reports a directory as PermissionError
            raise ConfigError(Problem(source, "", "a YAML file", "a directory")) from exc
        reason = exc.strerror or type(exc).__name__
        raise ConfigError(
            Problem(source, "", "a readable YAML file", f"a file that cannot be read ({reason})")
        ) from exc
    if len(raw) > MAX_YAML_BYTES:
        raise ConfigError(
            Problem(
                source,
                "",
                f"a YAML file of at most {MAX_YAML_BYTES // (1 << 20)} MiB",
                f"a larger file (more than {MAX_YAML_BYTES} bytes)",
            )
        )
    return raw


def _decode(raw: bytes, source: str) -> str:
    """The file's text, or a ConfigError naming the first byte that is not UTF-8."""
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        found = f"byte 0x{raw[exc.start]:02x}, which is not UTF-8"
        raise ConfigError(Problem(source, "", "a UTF-8 text file", found, line=line)) from exc


def _read_capped(source: str, cap: int) -> bytes:
    """At most ``cap + 1`` bytes of ``source``; a FIFO is opened without waiting for a writer."""
    flags = os.O_RDONLY | getattr(os, "O_BINARY", 0) | getattr(os, "O_NONBLOCK", 0)
    fd = os.open(source, flags)
    try:
        if hasattr(os, "O_NONBLOCK"):
            os.set_blocking(fd, True)
        chunks: list[bytes] = []
        size = 0
        while size <= cap:
            chunk = os.read(fd, min(cap + 1 - size, 1 << 16))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


class _NodeLimit(Exception):
    """The document holds more YAML nodes than :data:`MAX_YAML_NODES`, or an alias to itself."""

    def __init__(self, expected: str, found: str, mark: yaml.Mark):
        super().__init__(found)
        self.expected = expected
        self.found = found
        self.mark = mark


class _BoundedLoader(yaml.SafeLoader):
    """A SafeLoader that stops composing past :data:`MAX_YAML_NODES` nodes.

    A scalar that PyYAML recognises but cannot build (a timestamp 2001-13-01,
    ``!!int abc``) becomes a ConstructorError with its line.
    """

    def __init__(self, stream: str):
        super().__init__(stream)
        self.composed = 0

    def compose_node(self, parent, index):
        self.composed += 1
        if self.composed > MAX_YAML_NODES:
            raise _NodeLimit(
                _NODES_TEXT, f"more than {MAX_YAML_NODES}", self.peek_event().start_mark
            )
        return super().compose_node(parent, index)

    def construct_object(self, node, deep=False):
        try:
            return super().construct_object(node, deep=deep)
        except (ValueError, TypeError, OverflowError) as exc:
            value = node.value if isinstance(node, yaml.ScalarNode) else node.tag
            shown = value if len(value) <= 40 else value[:37] + "..."
            raise yaml.constructor.ConstructorError(
                None, None, f"{shown!r}, which cannot be read ({exc})", node.start_mark
            ) from exc


def _check_expansion(root: yaml.Node) -> None:
    """Count the nodes of ``root`` with every alias expanded; refuse past the limit or a cycle.

    The walk stops at :data:`MAX_YAML_NODES` visits, so an alias bomb (nine
    levels of nine aliases) costs no more than a file of that many nodes, and
    nothing is constructed before it passes.
    """

    def children(node: yaml.Node):
        if isinstance(node, yaml.MappingNode):
            for key, value in node.value:
                yield key
                yield value
        elif isinstance(node, yaml.SequenceNode):
            yield from node.value

    count = 1
    on_path = {id(root)}
    stack = [(root, children(root))]
    while stack:
        node, todo = stack[-1]
        child = next(todo, None)
        if child is None:
            stack.pop()
            on_path.discard(id(node))
            continue
        if id(child) in on_path:
            raise _NodeLimit(
                "YAML without recursive aliases",
                "an alias used inside the node it names",
                node.start_mark,  # the alias's parent: an alias keeps no position of its own
            )
        count += 1
        if count > MAX_YAML_NODES:
            found = f"more than {MAX_YAML_NODES} once aliases are expanded"
            raise _NodeLimit(_NODES_TEXT, found, child.start_mark)
        if isinstance(child, (yaml.MappingNode, yaml.SequenceNode)):
            on_path.add(id(child))
            stack.append((child, children(child)))


def _parse_yaml(text: str, source: str) -> tuple[yaml.Node | None, Any]:
    """Compose the YAML node tree (for line numbers), bound it, and construct the data from it."""
    loader = None
    try:
        loader = _BoundedLoader(text)  # the reader checks for unprintable characters here
        node = loader.get_single_node()
        if node is not None:
            _check_expansion(node)
        data = loader.construct_document(node) if node is not None else None
    except _NodeLimit as exc:
        line = exc.mark.line + 1
        raise ConfigError(Problem(source, "", exc.expected, exc.found, line=line)) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        hint = exc.context or ""
        if hint and exc.context_mark is not None and exc.context_mark.line + 1 != line:
            hint += f" on line {exc.context_mark.line + 1}"
        found = (
            (exc.problem or str(exc).splitlines()[0]).removeprefix("but ").removeprefix("found ")
        )
        if "'\\t'" in found:
            hint = "YAML indents with spaces, never tabs"
        raise ConfigError(Problem(source, "", "valid YAML", found, hint, line)) from exc
    except yaml.reader.ReaderError as exc:
        line = text[: exc.position].count("\n") + 1
        column = exc.position - (text.rfind("\n", 0, exc.position) + 1) + 1
        code = exc.character if isinstance(exc.character, int) else ord(exc.character)
        found = f"the unprintable character #x{code:04x} at column {column}"
        raise ConfigError(Problem(source, "", "valid YAML", found, exc.reason, line)) from exc
    except yaml.YAMLError as exc:
        raise ConfigError(Problem(source, "", "valid YAML", str(exc).splitlines()[0])) from exc
    except RecursionError as exc:
        raise ConfigError(Problem(source, "", "valid YAML", "nesting too deep to read")) from exc
    except (ValueError, TypeError, OverflowError) as exc:
        found = f"a value that cannot be read ({exc})"
        raise ConfigError(Problem(source, "", "valid YAML", found)) from exc
    finally:
        if loader is not None:
            loader.dispose()
    return node, data


def key_lines(root: yaml.Node, source: str, problems: list[Problem]) -> dict[str, int]:
    """Map each dotted key path to its 1-based line; report keys given twice.

    Parameters
    ----------
    root : yaml.Node
        The document's node tree (:func:`read_yaml`).
    source : str
        The file's name, for problems.
    problems : list of Problem
        A key given twice is appended here (the last one wins).

    Returns
    -------
    dict
        ``{"environment.k_c": 2, "controller.P_f[0]": 9, ...}``; ``""`` is the
        document's first line.
    """
    lines: dict[str, int] = {}

    def walk(node: yaml.Node, prefix: str, on_path: frozenset[int]) -> None:
        if id(node) in on_path:  # a recursive alias
            return
        on_path = on_path | {id(node)}
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge" or not isinstance(
                    key_node, yaml.ScalarNode
                ):
                    continue
                path = f"{prefix}.{key_node.value}" if prefix else key_node.value
                line = key_node.start_mark.line + 1
                if path in lines:
                    for stale in [p for p in lines if p.startswith((f"{path}.", f"{path}["))]:
                        del lines[stale]  # the last one wins: report its own keys only
                    problems.append(
                        Problem(
                            source,
                            path,
                            "each key at most once",
                            f"'{key_node.value}' again",
                            f"first given on line {lines[path]}; the last one would win",
                            line,
                        )
                    )
                lines[path] = line
                walk(value_node, path, on_path)
        elif isinstance(node, yaml.SequenceNode):
            for i, item in enumerate(node.value):
                lines.setdefault(f"{prefix}[{i}]", item.start_mark.line + 1)
                walk(item, f"{prefix}[{i}]", on_path)

    lines[""] = root.start_mark.line + 1
    walk(root, "", frozenset())
    return lines
