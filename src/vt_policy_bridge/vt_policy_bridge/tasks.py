"""Task presets: the paper's step budgets, action scales and scored sub-stages (Appendix F).

=======================  ===========  ============  ===================
task                     step budget  action scale  stages
=======================  ===========  ============  ===================
lift                     150          0.8           pick
transfer_tube            400          0.4           pick, insert
put_mug_in_dishwasher    600          0.8           pull, pick, place
plug_charger             600          0.6           pick, insert
=======================  ===========  ============  ===================

The table lives in ``vt_policy_bridge/config/tasks.yaml``; a deployment may pass its own file.
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path

from vt_msgs_py.errors import ConfigError
from vt_msgs_py.yaml_file import load_yaml


@dataclasses.dataclass(frozen=True)
class TaskPreset:
    """One task: how long a rollout may run and how strongly actions are applied.

    :param name: the key, e.g. ``transfer_tube``.
    :param title: as the paper's tables print it.
    :param step_budget: executed policy steps before the episode ends.
    :param action_scale: factor on the motion part of each action.
    :param stages: sub-stages scored per trial, in order.
    :param prompt: the default language instruction.
    """

    name: str
    title: str
    step_budget: int
    action_scale: float
    stages: tuple[str, ...]
    prompt: str


def default_tasks_path() -> Path:
    return Path(str(resources.files('vt_policy_bridge').joinpath('config/tasks.yaml')))


def load_tasks(path: str | Path | None = None) -> dict[str, TaskPreset]:
    """All presets of a tasks file (the shipped one by default), validated."""
    source = Path(path) if path else default_tasks_path()
    doc = load_yaml(source, 'tasks file')
    if not isinstance(doc, dict) or not doc:
        raise ConfigError(source.name, '', 'expected a mapping of task name -> preset')
    tasks: dict[str, TaskPreset] = {}
    for name, entry in doc.items():
        if not isinstance(entry, dict):
            raise ConfigError(source.name, str(name), 'expected a mapping')
        budget, scale, stages = entry.get('step_budget'), entry.get('action_scale'), entry.get('stages')
        if not isinstance(budget, int) or isinstance(budget, bool) or budget < 1:
            raise ConfigError(source.name, f'{name}.step_budget', f'{budget!r} is not a positive integer')
        if not isinstance(scale, (int, float)) or isinstance(scale, bool) or not 0 < scale <= 2:
            raise ConfigError(source.name, f'{name}.action_scale', f'{scale!r} is not in (0, 2]')
        if not isinstance(stages, list) or not stages or not all(isinstance(s, str) and s for s in stages):
            raise ConfigError(source.name, f'{name}.stages', f'{stages!r} is not a list of stage names')
        if len(set(stages)) != len(stages):
            raise ConfigError(source.name, f'{name}.stages', f'{stages!r} repeats a stage')
        tasks[str(name)] = TaskPreset(str(name), str(entry.get('title', name)), budget, float(scale),
                                      tuple(stages), str(entry.get('prompt', '')))
    return tasks


def get_task(name: str, path: str | Path | None = None) -> TaskPreset:
    """One preset by name; the error lists the known names."""
    tasks = load_tasks(path)
    try:
        return tasks[name]
    except KeyError:
        raise ConfigError(str(path or 'tasks.yaml'), 'task', f'{name!r} is not one of {", ".join(tasks)}') from None
