"""Which floating-point code paths a run took, so that a rerun can be read against it.

A trained recognizer is bit-identical between runs on one CPU at one torch
thread count. On another CPU it can differ: torch's matrix products go to
Intel's oneMKL, whose automatic branch is picked by CPU vendor and
instruction set, and torch's own kernels are picked by instruction set
(``torch.backends.cpu.get_cpu_capability()``). oneMKL documents one branch
as the same on Intel and other x86 CPUs, ``MKL_CBWR=COMPATIBLE``; its
``AVX2`` and ``AVX512`` branches are documented for Intel CPUs.
``ATEN_CPU_CAPABILITY`` pins torch's kernels. Both are read once, before the
process's first matrix product, so they belong in the environment the
process starts with.

Results files and verification reports record them (``hardware.numerics``)
so that a rerun that differs names the paths that differ.
``benchmarks/portable_numerics.py`` measures what each setting changes on
the CPU it runs on, and what it costs.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

__all__ = [
    "NUMERICS_ENV",
    "PORTABLE_ENV",
    "cpuinfo_field",
    "numerics_differences",
    "numerics_info",
    "torch_threads",
]

#: The settings that pick the paths: oneMKL's branch, torch's kernels and the
#: kernels of numpy's OpenBLAS. Each library reads its setting once.
NUMERICS_ENV = ("MKL_CBWR", "ATEN_CPU_CAPABILITY", "OPENBLAS_CORETYPE")

#: oneMKL's vendor-neutral branch, and a torch kernel set that x86 server CPUs
#: of the last decade have (on CPUs without AVX-512 torch would pick it anyway).
#: To be set in the environment before Python starts. Not a default: the
#: shipped rows were made without it, and it costs 1.2-1.5x in training time
#: (``benchmarks/portable_numerics.py``).
PORTABLE_ENV = {"MKL_CBWR": "COMPATIBLE", "ATEN_CPU_CAPABILITY": "avx2"}


def cpuinfo_field(key: str) -> str | None:
    """The first ``key`` value of ``/proc/cpuinfo`` (key matched case-blind); ``None`` if absent."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        name, sep, value = line.partition(":")
        if sep and name.strip().lower() == key:
            return value.strip()
    return None


def torch_threads() -> int:
    """The intra-op thread count of torch in this process.

    torch is imported here, not read only where some code path already loaded
    it: a run whose suite came from a warm cache loaded no torch for the
    floors, so its record said ``None`` where the same run on a cold cache
    (which rolls out the TorchRL actors) said 1, and ``merge`` refused the two.
    """
    import torch

    return int(torch.get_num_threads())


def numerics_info() -> dict[str, Any]:
    """The CPU vendor, torch's kernel set and :data:`NUMERICS_ENV` (torch imported, as above)."""
    import torch

    capability = str(torch.backends.cpu.get_cpu_capability())
    return {
        "cpu_vendor": cpuinfo_field("vendor_id"),
        "torch_cpu_capability": capability,
        "env": {name: os.environ.get(name) for name in NUMERICS_ENV},
    }


def _paths(numerics: dict[str, Any]) -> dict[str, Any]:
    return {
        "cpu_vendor": numerics.get("cpu_vendor"),
        "torch_cpu_capability": numerics.get("torch_cpu_capability"),
        **(numerics.get("env") or {}),
    }


def numerics_differences(submitted: dict[str, Any] | None, rerun: dict[str, Any]) -> list[str]:
    """``"name: submitted -> rerun"`` for each path that differs.

    A submission made before these were recorded has none, and ``[]`` is
    returned: nothing is known to differ. A vendor or kernel set that one
    side does not know (``None``: a file written before torch was always
    imported for the record) is not a difference;
    an unset setting is.
    """
    if not submitted:
        return []
    before, after = _paths(submitted), _paths(rerun)
    known = ("cpu_vendor", "torch_cpu_capability")
    return [
        f"{name}: {before.get(name)} -> {after.get(name)}"
        for name in (*known, *NUMERICS_ENV)
        if before.get(name) != after.get(name)
        and (name not in known or None not in (before.get(name), after.get(name)))
    ]
