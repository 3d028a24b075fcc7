"""Import a file of ``benchmarks/`` or ``scripts/`` as a module, for the tests of those scripts.

The scripts are not a package: each test loads a fresh copy from its path.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def load_module(relative_path: str) -> ModuleType:
    """A fresh import of ``ROOT / relative_path``, named after its file.

    It is registered in ``sys.modules`` before it runs, as an import would be:
    a dataclass there resolves its annotations through its module.
    """
    path = ROOT / relative_path
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None, path
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module
