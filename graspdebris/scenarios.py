"""Bundled scenarios: a debris mesh under models/debris with its config under configs/."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from .errors import UsageError
from .resources import data_dir


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    mesh: Path
    config: Path
    units: str
    scale: float


def _index() -> dict:
    with open(data_dir("configs") / "scenarios.toml", "rb") as f:
        return tomllib.load(f)


def default_scenario_name() -> str:
    return str(_index()["default"])


def list_scenarios() -> list[Scenario]:
    idx = _index()
    return [_make(name, v) for name, v in idx.items() if isinstance(v, dict)]


def _make(name: str, v: dict) -> Scenario:
    return Scenario(
        name=name,
        description=str(v.get("description", "")),
        mesh=data_dir("models") / "debris" / v["mesh"],
        config=data_dir("configs") / v["config"],
        units=str(v.get("units", "m")),
        scale=float(v.get("scale", 1.0)),
    )


def get_scenario(name: str | None = None) -> Scenario:
    """The scenario ``name`` (default: the bundled default). UsageError if unknown."""
    idx = _index()
    key = default_scenario_name() if name is None else name
    if key not in idx or not isinstance(idx[key], dict):
        known = ", ".join(k for k, v in idx.items() if isinstance(v, dict))
        raise UsageError(f"unknown scenario {name!r} (known: {known})")
    return _make(key, idx[key])
