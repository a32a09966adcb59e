"""The machine line every benchmark prints, and a timer."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def describe() -> str:
    """CPU model, cores, Python and numpy versions."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"machine: {cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
            f"numpy {np.__version__}")


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    """``fn()`` and its wall time [s]."""
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t
