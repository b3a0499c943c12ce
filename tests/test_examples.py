from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ik_example_finishes_on_its_own() -> None:
    done = subprocess.run(
        [sys.executable, str(ROOT / "examples" / "ik_demo.py")],
        capture_output=True,
        text=True,
        timeout=120,
        check=True,
    )
    assert done.stdout.count("reached;") == 10
    assert done.stdout.count("unreachable") == 2
