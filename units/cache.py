"""Where kneecosim keeps what it can rebuild (built FMUs, unpacked FMUs, signed distance
fields): ``$KNEECOSIM_CACHE`` or ``~/.cache/kneecosim``. Deleting it costs only time."""
from __future__ import annotations

import os
from pathlib import Path


def user_cache(*parts: str) -> Path:
    """The cache folder, or a folder inside it (not created here)."""
    root = os.environ.get("KNEECOSIM_CACHE") or Path.home() / ".cache" / "kneecosim"
    return Path(root, *parts)
