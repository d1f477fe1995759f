"""What a report says about the machine and the software it ran on."""

from __future__ import annotations

import os
import platform
from importlib import metadata


def cpu_name() -> str:
    """The CPU model from /proc/cpuinfo, else what platform reports."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def package_versions(names=("ellipgrasp", "numpy", "scipy", "trimesh", "matplotlib", "pybullet")) -> dict[str, str]:
    """Installed versions of the packages a result depends on ('not installed' where missing)."""
    versions = {"python": platform.python_version()}
    for name in names:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


def machine_info() -> dict[str, object]:
    """CPU, core count, operating system and package versions."""
    return {
        "cpu": cpu_name(),
        "cores": os.cpu_count(),
        "system": f"{platform.system()} {platform.release()}",
        "versions": package_versions(),
    }
