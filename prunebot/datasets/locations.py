"""Where the 3D2cut sample annotations live on this machine (they are not shipped).

`PRUNEBOT_3D2CUT_DIR` names the folder; without it, `<repository root>/../shared/data/3d2cut`
is used, the repository root being the folder above the `prunebot` package.
"""

from __future__ import annotations

import os
from pathlib import Path

ENV_VAR = "PRUNEBOT_3D2CUT_DIR"
_REPOSITORY_ROOT = Path(__file__).resolve().parent.parent.parent


def three_d2cut_dir() -> Path:
    """The folder of 3D2cut annotation files (it may not exist)."""
    named = os.environ.get(ENV_VAR)
    if named:
        return Path(named)
    return _REPOSITORY_ROOT.parent / "shared" / "data" / "3d2cut"
