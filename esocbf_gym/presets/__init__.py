"""The configs and presets the commands read by default, shipped inside the package.

The commands find them with `importlib.resources`, so they work from an installed wheel as from a
checkout. The repository's ``configs/`` folder holds the same files as the copies users read and
edit (tests/test_presets.py keeps the two byte-identical).

| preset | read by |
|---|---|
| ``paper_eso.yaml`` | ``esocbf-gym reproduce`` (section VI without input delay, ESO) |
| ``paper_peso.yaml`` | ``esocbf-gym reproduce`` (section VI with input delay, PESO) |
| ``sound.yaml`` | ``esocbf_gym.filter.config.SOUND_PRESET``, ``esocbf-gym demo`` |
| ``train_reach_filter.yaml`` | the learning experiment on PandaReach-v0 (``--filter-config``) |
| ``campaigns/default.yaml`` | ``esocbf-gym campaign`` and ``tune`` (the randomized campaign's envelope) |
| ``sweeps/*.yaml`` | ``esocbf-gym sweep`` specs (``smoke.yaml``: the tiny one) |

The folders mirror ``configs/``, so the relative paths inside the files (``../sound.yaml``) resolve
among the packaged copies as among the user-facing ones.

>>> from esocbf_gym import presets
>>> presets.load("sound")["margin"]
'sound'
"""

from __future__ import annotations

import atexit
import contextlib
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["load", "names", "path"]

# Files extracted from a zipped install live until the interpreter exits (importlib.resources.as_file).
_extracted = contextlib.ExitStack()
atexit.register(_extracted.close)


def _walk(folder: Any, prefix: str) -> list[str]:
    out = []
    for r in folder.iterdir():
        if r.is_dir() and r.name != "__pycache__":
            out += _walk(r, f"{prefix}{r.name}/")
        elif r.name.endswith(".yaml"):
            out.append(prefix + r.name)
    return out


def names() -> tuple[str, ...]:
    """The packaged presets as paths relative to the package, ``/``-separated (``"sound.yaml"``,
    ``"campaigns/default.yaml"``), sorted."""
    return tuple(sorted(_walk(resources.files(__name__), "")))


def _resource(name: str) -> Any:
    if not isinstance(name, str):
        raise TypeError(f"preset name must be a str, got {type(name).__name__}")
    fname = name if name.endswith(".yaml") else f"{name}.yaml"
    if fname not in names():
        allowed = ", ".join(n.removesuffix(".yaml") for n in names())
        raise ValueError(f"unknown preset {name!r}; allowed: {allowed}")
    return resources.files(__name__).joinpath(*fname.split("/"))


def path(name: str) -> Path:
    """Path on disk of the packaged preset ``name`` (``"sound"``, ``"sound.yaml"``,
    ``"campaigns/default"``); ValueError listing the presets for an unknown name."""
    res = _resource(name)
    if isinstance(res, Path):
        return res
    return _extracted.enter_context(resources.as_file(res))  # pragma: no cover (zipped install)


def load(name: str) -> Any:
    """The packaged preset ``name`` parsed with `yaml.safe_load` (a fresh object on every call)."""
    import yaml

    return yaml.safe_load(_resource(name).read_text(encoding="utf-8"))
