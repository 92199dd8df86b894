"""Reading a case: TOML files read with bounds, presets resolved, ``--set`` overrides applied by
dotted key (list entries by index or name), and the result validated, every problem reported
with its key."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from .. import presets
from .._reading import NotRegular, TooLarge, read_regular
from ..errors import CaseError
from .problems import case_problems, dotted, schema_problems
from .schema import Case


def load_case(path: str | Path, overrides: list[str] | dict[str, Any] | None = None) -> Case:
    """Read, resolve presets in, override and validate a case file.

    Parameters
    ----------
    path : str or Path
        The case file (TOML, UTF-8, at most 16 MiB).
    overrides : list of str or dict, optional
        ``"dotted.key=value"`` strings (values in TOML syntax, bare words as strings), or a
        mapping of dotted keys to values, applied before validation
        (``["run.speed_kmh=200", "pantographs.trailing.offset=-40"]``).

    Returns
    -------
    Case
        The validated case, SI units throughout (except keys named otherwise, ``speed_kmh``).

    Raises
    ------
    CaseError
        Every problem found, each with the file, the key and the reason.
    """
    path = Path(path)
    raw = read_toml(path)
    try:
        return case_from_dict(raw, overrides)
    except CaseError as err:
        raise err.located(str(path)) from None


MAX_FILE_BYTES = 16 * 2**20  # far above any case or study; a bigger file is not one
MAX_DEPTH = 16  # tables and arrays nested deeper than this are not a case


def read_toml(path: Path, *, key: str | None = None, what: str = "the file") -> dict[str, Any]:
    """Parse a TOML file, refusing what is not UTF-8 text, too large or nested too deeply
    (CaseError naming ``path``, or ``key`` when given)."""
    def fail(reason: str) -> CaseError:
        return CaseError(reason, key=key) if key else CaseError(reason, file=str(path))

    try:
        data = read_regular(path, MAX_FILE_BYTES)
    except TooLarge:
        raise fail(f"{what} is larger than {MAX_FILE_BYTES / 2**20:.0f} MiB, the most a case or study file "
                   "holds") from None
    except NotRegular:
        raise fail(f"{what} {str(path)!r} is not a regular file (a device, a FIFO or a folder)") from None
    except OSError as err:
        raise fail(f"cannot read {what} {str(path)!r} ({err.strerror})") from None
    if data.startswith((b"\xff\xfe", b"\xfe\xff")) or b"\x00" in data:
        raise fail(f"{what} is not UTF-8 text (binary, or UTF-16); save it as UTF-8")
    try:
        text = data.decode("utf-8-sig")  # a byte-order mark (as some Windows editors write) is fine
    except UnicodeDecodeError as err:
        raise fail(f"{what} is not UTF-8 text (byte {err.start}: {data[err.start:err.start + 1]!r}); "
                   "save it as UTF-8") from None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise fail(f"{what} is not valid TOML: {err}") from None
    except RecursionError:
        raise fail(f"{what} nests tables or arrays more than {MAX_DEPTH} levels deep") from None
    if _depth(raw) > MAX_DEPTH:
        raise fail(f"{what} nests tables or arrays more than {MAX_DEPTH} levels deep")
    return raw


def _depth(value: Any) -> int:
    """How deeply tables and arrays nest in parsed TOML (iterative: no recursion limit)."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        node, level = stack.pop()
        if isinstance(node, dict | list):
            deepest = max(deepest, level + 1)
            if level + 1 <= MAX_DEPTH:
                stack.extend((child, level + 1) for child in (node.values() if isinstance(node, dict) else node))
    return deepest


def case_from_dict(raw: dict[str, Any], overrides: list[str] | dict[str, Any] | None = None) -> Case:
    """Validate a case given as plain data (the parsed TOML).

    Parameters
    ----------
    raw : dict
        The case's tables and keys, as ``tomllib`` would parse them.
    overrides : list of str or dict, optional
        As for `load_case`.

    Returns
    -------
    Case
        The validated case.

    Raises
    ------
    CaseError
        Every problem found, in one error, each with its key (pantographs named, as overrides
        address them).
    """
    parsed = _parse_overrides(overrides)
    if _depth(raw) > MAX_DEPTH or _depth(parsed) > MAX_DEPTH:
        raise CaseError(f"the case nests tables or arrays more than {MAX_DEPTH} levels deep")
    data = copy.deepcopy(raw)
    _name_pantographs(data)  # first, so that overrides may address pantographs by name
    for key, value in parsed.items():
        _set_dotted(data, key, value)
    _name_pantographs(data)  # again, for pantographs that the overrides brought in
    data = _resolve_presets(data)
    try:
        case = Case.model_validate(data)
    except ValidationError as err:
        raise CaseError.of(schema_problems(Case, err, data)) from None
    problems = case_problems(case)
    if problems:
        raise CaseError.of(problems)
    return case


def _parse_overrides(overrides) -> dict[str, Any]:
    if overrides is None:
        return {}
    if isinstance(overrides, dict):
        return dict(overrides)
    parsed = {}
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise CaseError(f"override {item!r} must look like key=value", key="--set")
        parsed[key.strip()] = parse_value(value.strip())
    return parsed


def parse_value(text: str) -> Any:
    """A TOML value (number, bool, array, inline table, quoted string) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise CaseError(f"the value nests arrays or tables more than {MAX_DEPTH} levels deep", key="--set") from None


def _set_dotted(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(node, list):
            index = _list_index(node, part, key)
            if last:
                node[index] = value
            else:
                node = node[index]
            continue
        if not isinstance(node, dict):
            raise CaseError(f"cannot set {key!r}: {'.'.join(parts[:i])!r} is not a table", key=key)
        if last:
            node[part] = value
        else:
            node = node.setdefault(part, {})


def _list_index(items: list, part: str, key: str) -> int:
    if part.isascii() and part.isdigit() and int(part) < len(items):  # "²" and "٣" are digits to str, not to int
        return int(part)
    names = [item.get("name") for item in items if isinstance(item, dict)]
    if part in names:
        return names.index(part)
    raise CaseError(f"no list entry {part!r} (give an index or a name)", key=key)


def _merge(base: dict, top: dict) -> dict:
    """Deep merge: tables merge key by key, everything else in ``top`` replaces ``base``."""
    merged = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _resolve_presets(data: dict) -> dict:
    catenary = data.get("catenary")
    if isinstance(catenary, dict) and "preset" in catenary:
        base = _preset("catenaries", catenary["preset"], "catenary.preset")
        data["catenary"] = _merge(base, {k: v for k, v in catenary.items() if k != "preset"})
    flexible = data["catenary"].get("flexible") if isinstance(data.get("catenary"), dict) else None
    if isinstance(flexible, dict) and "preset" in flexible:  # a portal line's flexible side
        base = _preset("catenaries", flexible["preset"], "catenary.flexible.preset")
        data["catenary"]["flexible"] = _merge(base, {k: v for k, v in flexible.items() if k != "preset"})
    pantographs = data.get("pantographs")
    if isinstance(pantographs, list):
        for i, panto in enumerate(pantographs):
            if isinstance(panto, dict) and "preset" in panto:
                base = _preset("pantographs", panto["preset"], dotted(("pantographs", i, "preset"), data))
                pantographs[i] = _merge(base, {k: v for k, v in panto.items() if k != "preset"})
    return data


def _preset(kind: str, name: Any, key: str) -> dict:
    try:
        data = presets.get(kind, str(name))
    except KeyError as err:
        raise CaseError(err.args[0], key=key) from None
    data["preset"] = data.pop("name")  # the preset's name and citation stay in the case (Result.citations)
    return data


def _name_pantographs(data: dict) -> None:
    """Unnamed pantographs are called leading/trailing (by offset) or pantograph<i>."""
    pantographs = data.get("pantographs")
    if not isinstance(pantographs, list) or not all(isinstance(p, dict) for p in pantographs):
        return
    if len(pantographs) <= 2:
        order = sorted(range(len(pantographs)), key=lambda i: -_number(pantographs[i].get("offset", 0.0)))
        labels = dict(zip(order, ("leading", "trailing")))
    else:
        labels = {i: f"pantograph{i + 1}" for i in range(len(pantographs))}
    for i, panto in enumerate(pantographs):
        panto.setdefault("name", labels[i])


def _number(value: Any) -> float:
    return float(value) if isinstance(value, (int, float)) else 0.0
