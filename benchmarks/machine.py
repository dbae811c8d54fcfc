"""What machine a benchmark ran on, for the header of its output (shared by the benchmark scripts)."""

from __future__ import annotations

import datetime
import os
import platform
from pathlib import Path


def describe() -> dict:
    """date (ISO, local), node, CPU model, usable cores, load averages (1, 5, 15 min) as text."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return {
        "date": datetime.datetime.now().astimezone().isoformat(timespec="seconds"),
        "node": platform.node(),
        "cpu": cpu,
        "nproc": usable,
        "load": load,
    }
