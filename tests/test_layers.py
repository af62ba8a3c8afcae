"""Architecture rules: the headless core imports without textual; layers import downwards."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

CORE = ["dmp_teach.dmp", "dmp_teach.storage", "dmp_teach.sim", "dmp_teach.workflow"]


@pytest.mark.parametrize("module", [*CORE, "dmp_teach.robot", "dmp_teach.errors"])
def test_core_imports_without_textual(module: str) -> None:
    code = (
        "import importlib, json, sys\n"
        f"importlib.import_module({module!r})\n"
        "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] == 'textual')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout
    assert json.loads(out.strip().splitlines()[-1]) == []


FORBIDDEN = {
    "dmp_teach.dmp": [
        "dmp_teach.storage",
        "dmp_teach.sim",
        "dmp_teach.workflow",
        "dmp_teach.ui",
        "dmp_teach.cli",
        "dmp_teach.robot",
    ],
    "dmp_teach.storage": ["dmp_teach.sim", "dmp_teach.workflow", "dmp_teach.ui", "dmp_teach.cli"],
    "dmp_teach.sim": ["dmp_teach.storage", "dmp_teach.workflow", "dmp_teach.ui", "dmp_teach.cli"],
    "dmp_teach.workflow": ["dmp_teach.ui", "dmp_teach.cli"],
}


@pytest.mark.parametrize("module", sorted(FORBIDDEN))
def test_layers_import_only_downwards(module: str) -> None:
    code = (
        "import importlib, json, sys\n"
        f"importlib.import_module({module!r})\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, capture_output=True, text=True
    ).stdout
    loaded = json.loads(out.strip().splitlines()[-1])
    bad = [m for m in loaded for f in FORBIDDEN[module] if m == f or m.startswith(f + ".")]
    assert bad == [], f"{module} pulls in {bad}"
