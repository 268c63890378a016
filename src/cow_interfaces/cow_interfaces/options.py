"""Typed options: how every model package declares its section of a scenario, once.

A section is a frozen dataclass whose fields are made by :func:`option` (a default, one line of
documentation, the unit, how the value is validated) or :func:`section` (a nested section) or
:func:`items` (a list of typed items, e.g. the stenoses). The package that owns the physics
owns its section (``cow_network.options.OneDOptions``, ``cow_cam.options.CamOptions``, …); the
coordinator's ``Scenario`` composes them. From the one definition come:

* :func:`build` — a section from a mapping (a scenario file's, an override's, a node command's
  parameters), strict: unknown keys (with the valid ones and a close match in the message),
  wrong types and values out of range are one-line ``ConfigError``\\ s naming the file (or the
  override) and the field;
* :func:`to_dict` — the section as the plain mapping a node command carries (JSON);
* :func:`defaults_lines` — the documented default block of docs/scenarios.md.

A node's adapter rebuilds its typed options from the command with :func:`build` as well, so a
default is never restated where it is read: a missing key takes the dataclass's default."""
from __future__ import annotations

import copy
import dataclasses
import difflib
import os
from dataclasses import field

from cow_interfaces.errors import ConfigError


def option(default, doc, *, lo=None, hi=None, kind=None, choices=None, nullable=False,
           path=False, check=None, omit_none=False, unit=None, required=False):
    """A field: its default, one line of documentation and how it is validated.

    kind: int | float | bool | str | list | "map" (a mapping whose content the owning package
    checks with ``check``); lo/hi: the allowed range; choices: the allowed values; nullable: None
    allowed; path: an input file, resolved relative to the scenario file; check(where, key,
    value) → the value (checked, possibly normalised; raises ConfigError); omit_none: left out of
    the command parameters while None; unit: the unit of a number (documentation); required:
    the mapping must give it (``default`` only stands in the documentation)."""
    md = {"doc": doc, "lo": lo, "hi": hi, "kind": kind, "choices": choices,
          "nullable": nullable, "path": path, "check": check, "omit_none": omit_none,
          "unit": unit, "required": required}
    if isinstance(default, (list, dict)):
        return field(default_factory=lambda: copy.deepcopy(default), metadata=md)
    return field(default=default, metadata=md)


def section(cls, doc, nullable=False, flatten=False):
    """A nested section of type ``cls`` (its defaults are the section's); ``nullable``: absent
    (None) by default, a mapping when given; ``flatten``: its fields sit at the parent's level
    in files and commands (a package's fields of the top level, e.g. the network's)."""
    md = {"doc": doc, "kind": "section", "nullable": nullable, "flatten": flatten, "cls": cls}
    if nullable:
        return field(default=None, metadata=md)
    return field(default_factory=cls, metadata=md)


def items(cls, doc, nullable=False):
    """A list of typed items of ``cls`` (each built and checked like a section; a tuple in the
    options, a list in the command); ``nullable``: None (no list at all) allowed."""
    return field(default=None if nullable else (), metadata={
        "doc": doc, "kind": "items", "item": cls, "nullable": nullable})


def fields_of(cls):
    """The option fields of a section (not the bookkeeping ones marked ``skip``)."""
    return [f for f in dataclasses.fields(cls) if not f.metadata.get("skip")]


def _flat_fields(cls):
    """(field, the flattened section field it belongs to or None) for every key a mapping of
    ``cls`` may have: its own fields and those of its flattened sections."""
    out = []
    for f in fields_of(cls):
        if f.metadata.get("flatten"):
            out.extend((g, f) for g in fields_of(f.metadata["cls"]))
        else:
            out.append((f, None))
    return out


def default_of(f):
    return f.default_factory() if f.default is dataclasses.MISSING else f.default


def valid_keys(cls) -> list:
    return [f.name for f, _ in _flat_fields(cls)]


def unknown_fields(where, given, valid, prefix="", what="field"):
    """Raise a one-line ConfigError when the mapping ``given`` has keys outside ``valid``:
    "<where>: unknown field 'cam.enabeld' (did you mean 'cam.enabled'? valid: …)" — the keys
    with the section's ``prefix``, a close match if there is one, every valid key."""
    unknown = [k for k in given if k not in valid]
    if not unknown:
        return
    names = ", ".join(f"'{prefix}{k}'" for k in sorted(map(str, unknown)))
    close = difflib.get_close_matches(str(unknown[0]), [str(v) for v in valid], n=1)
    hint = f"did you mean '{prefix}{close[0]}'? " if close else ""
    raise ConfigError(f"{where}: unknown {what}{'s' if len(unknown) > 1 else ''} {names} "
                      f"({hint}valid: {', '.join(map(str, valid)) or 'none'})")


def _value(where, key, f, v):
    """One option value, validated (and converted to its kind)."""
    md = f.metadata
    kind, lo, hi = md.get("kind"), md.get("lo"), md.get("hi")
    if v is None and md.get("nullable"):
        return None
    if md.get("choices") is not None:
        if v not in md["choices"]:
            close = difflib.get_close_matches(str(v), [str(c) for c in md["choices"]], n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ConfigError(f"{where}: field '{key}' must be one of "
                              f"{', '.join(map(str, md['choices']))} (got {v!r}{hint})")
    elif kind is bool:
        if not isinstance(v, bool):
            raise ConfigError(f"{where}: field '{key}' must be true or false (got {v!r})")
    elif kind in (int, float):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(f"{where}: field '{key}' must be a number (got {v!r})")
        if v != v or v in (float("inf"), float("-inf")):
            raise ConfigError(f"{where}: field '{key}' must be a finite number (got {v!r})")
        if kind is int and float(v) != int(v):
            raise ConfigError(f"{where}: field '{key}' must be an integer (got {v!r})")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise ConfigError(f"{where}: field '{key}' = {v} outside {lo:g}..{hi:g}")
        v = kind(v)
    elif kind is str:
        if not isinstance(v, str):
            raise ConfigError(f"{where}: field '{key}' must be a string (got {v!r})")
    elif kind is list:
        if not isinstance(v, (list, tuple)):
            raise ConfigError(f"{where}: field '{key}' must be a list")
        v = list(v)
    elif kind == "map":
        if not isinstance(v, dict):
            raise ConfigError(f"{where}: field '{key}' must be a mapping")
    v = copy.deepcopy(v)
    if md.get("check") is not None:
        out = md["check"](where, key, v)
        v = v if out is None else out
    return v


def build(cls, where, given, prefix=""):
    """A section of type ``cls`` from the mapping ``given`` (None: every default); ``where``
    names the file or the override in errors, ``prefix`` the section's place ('oned.')."""
    if given is None:
        given = {}
    if dataclasses.is_dataclass(given) and not isinstance(given, type):
        given = to_dict(given)
    if not isinstance(given, dict):
        raise ConfigError(f"{where}: '{prefix.rstrip('.') or 'top level'}' must be a mapping "
                          f"(got {type(given).__name__})")
    known = {f.name: (f, owner) for f, owner in _flat_fields(cls)}
    removed = getattr(cls, "REMOVED", {})
    for key in given:
        if key in removed:
            raise ConfigError(f"{where}: field '{prefix}{key}' was removed: {removed[key]}")
    unknown_fields(where, given, list(known), prefix)
    kwargs, flat = {}, {}
    for key, (f, owner) in known.items():
        if key not in given:
            if f.metadata.get("required"):
                raise ConfigError(f"{where}: field '{prefix}{key}' is required "
                                  f"({f.metadata['doc']})")
            continue
        value = _field(where, prefix, f, given[key])
        if owner is None:
            kwargs[key] = value
        else:
            flat.setdefault(owner.name, {})[key] = value
    for f in fields_of(cls):
        if f.metadata.get("flatten"):
            sub = f.metadata["cls"](**flat.get(f.name, {}))
            _check(sub, where, prefix)
            kwargs[f.name] = sub
    obj = cls(**kwargs)
    _check(obj, where, prefix)
    return obj


def _field(where, prefix, f, val):
    """The value of one field of a mapping: a section built, items built, a value checked."""
    full = prefix + f.name
    kind = f.metadata.get("kind")
    if kind == "section":
        if val is None and f.metadata.get("nullable"):
            return None
        return build(f.metadata["cls"], where, val, full + ".")
    if kind == "items":
        if val is None and f.metadata.get("nullable"):
            return None
        if isinstance(val, (str, bytes, dict)) or not hasattr(val, "__iter__"):
            raise ConfigError(f"{where}: field '{full}' must be a list (got {val!r})")
        return tuple(build(f.metadata["item"], where, item, f"{full}[{i}].")
                     for i, item in enumerate(val))
    return _value(where, full, f, val)


def _check(obj, where, prefix):
    """A section's own cross-field check, ``check(where, prefix)``, if it has one."""
    check = getattr(obj, "check", None)
    if callable(check):
        check(where, prefix)


def to_dict(obj) -> dict:
    """A section as a plain mapping (nested sections and items as mappings, tuples as lists,
    a flattened section's fields at this level; fields marked omit_none left out while
    None)."""
    out = {}
    for f in fields_of(type(obj)):
        v = getattr(obj, f.name)
        kind = f.metadata.get("kind")
        if kind == "section":
            if f.metadata.get("flatten"):
                out.update(to_dict(v))
            elif v is None:
                if not f.metadata.get("omit_none", True):
                    out[f.name] = None
            else:
                out[f.name] = to_dict(v)
        elif kind == "items":
            out[f.name] = None if v is None else [to_dict(x) for x in v]
        elif v is None and f.metadata.get("omit_none"):
            continue
        else:
            out[f.name] = copy.deepcopy(list(v) if isinstance(v, tuple) else v)
    return out


def resolve_paths(obj, where, base_dir, prefix=""):
    """A copy of ``obj`` with its input-file fields (``path=True``) made absolute against
    ``base_dir``; a file that does not exist is a ConfigError naming the field and the path
    tried."""
    changes = {}
    for f in fields_of(type(obj)):
        v = getattr(obj, f.name)
        if f.metadata.get("kind") == "section":
            if v is not None:
                inner = prefix if f.metadata.get("flatten") else f"{prefix}{f.name}."
                changes[f.name] = resolve_paths(v, where, base_dir, inner)
        elif f.metadata.get("path") and isinstance(v, str) and v != "default":
            p = v if os.path.isabs(v) else os.path.join(base_dir, v)
            if not os.path.isfile(p):
                raise ConfigError(f"{where}: field '{prefix}{f.name}': file {v!r} not found "
                                  f"(looked for {os.path.abspath(p)})")
            changes[f.name] = os.path.abspath(p)
    return dataclasses.replace(obj, **changes) if changes else obj


def _yaml_scalar(v):
    import yaml

    return yaml.safe_dump(v, default_flow_style=True, width=1000).strip().removesuffix("...") \
        .strip()


def defaults_lines(cls, indent=0, column=36) -> list:
    """The documented default block of a section: every option with its default, its unit
    and its one-line documentation."""
    lines = []
    for f in fields_of(cls):
        md = f.metadata
        pad = "  " * indent
        doc = md["doc"] + (f" [{md['unit']}]" if md.get("unit") else "")
        if md.get("kind") == "section":
            if md.get("flatten"):
                lines.extend(defaults_lines(md["cls"], indent, column))
            elif md.get("nullable"):
                lines.append(f"{pad}{f.name}: null".ljust(column) + f"  # {doc}")
            else:
                lines.append(f"{pad}{f.name}:".ljust(column) + f"  # {doc}")
                lines.extend(defaults_lines(md["cls"], indent + 1, column))
            continue
        if md.get("kind") == "items":
            lines.append(f"{pad}{f.name}: {'null' if md.get('nullable') else '[]'}"
                         .ljust(column) + f"  # {doc}")
            continue
        text = f"{pad}{f.name}: {_yaml_scalar(_plain(default_of(f)))}"
        lines.append(text.ljust(column) + f"  # {doc}")
    return lines


def _plain(v):
    return list(v) if isinstance(v, tuple) else v
