"""Table configuration files (TOML), validated by :mod:`lutgen.table._schema`
before anything is written.

The configs in the repository's ``tables/`` folder are installed with the
package (as ``lutgen.configs``), so that a user without the repository can
name one (``lutgen generate paper --out paper.zarr``) or print it
(``lutgen config paper``).
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path

from .._errors import ConfigError
from ._schema import TableConfig, parse_config

__all__ = ["config_names", "config_text", "load_config"]


def _shipped() -> dict[str, str]:
    """Name -> TOML text of every config installed with the package."""
    try:
        root = resources.files("lutgen.configs")
    except ModuleNotFoundError:  # pragma: no cover - a broken install
        return {}
    out = {}
    for entry in root.iterdir():
        if entry.name.endswith(".toml") and entry.is_file():
            out[entry.name[: -len(".toml")]] = entry.read_text(encoding="utf-8")
    return dict(sorted(out.items()))


def config_names() -> list[str]:
    """Names of the configs installed with the package (``"paper"``, ...)."""
    return list(_shipped())


def config_text(name: str) -> str:
    """The TOML text of the installed config ``name``; :class:`ConfigError`
    listing the names if there is none."""
    shipped = _shipped()
    if name not in shipped:
        raise ConfigError(f"no config named {name!r}; the installed ones are: "
                          f"{', '.join(shipped) or 'none'}")
    return shipped[name]


def load_config(path: str | Path) -> TableConfig:
    """Read and validate a TOML table config.

    ``path`` is a file, or the name of an installed config (see
    :func:`config_names`) when no such file exists.
    """
    p = Path(path)
    if not p.exists() and isinstance(path, str) and path in _shipped():
        return _parse(config_text(path), f"{path} (installed config)")
    try:
        text = p.read_bytes()
    except OSError as exc:
        hint = ""
        if not p.exists():
            hint = f"; or name an installed config: {', '.join(config_names())}"
        raise ConfigError(f"cannot read config {str(p)!r}: {exc.strerror}{hint}") from None
    try:
        decoded = text.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p.name}: not valid TOML: {exc}") from None
    return _parse(decoded, p.name)


def _parse(text: str, where: str) -> TableConfig:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{where}: not valid TOML: {exc}") from None
    return parse_config(data)
