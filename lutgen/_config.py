"""Table configuration files (TOML), validated by :mod:`lutgen._schema`
before anything is written."""

from __future__ import annotations

import tomllib
from pathlib import Path

from ._schema import ConfigError, GridAxis, TableConfig, parse_config

__all__ = ["ConfigError", "GridAxis", "TableConfig", "load_config", "parse_config"]


def load_config(path: str | Path) -> TableConfig:
    """Read and validate a TOML table config."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read config {str(p)!r}: {exc.strerror}") from None
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{p.name}: not valid TOML: {exc}") from None
    return parse_config(data)
