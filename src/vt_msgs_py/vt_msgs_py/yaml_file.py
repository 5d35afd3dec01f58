"""Reading a YAML configuration file whose top level must be a mapping, with errors that name it.

Calibration files, scale files and the like share the three ways of going wrong (unreadable,
not YAML, not a mapping); each gets the same :class:`~vt_msgs_py.errors.ConfigError` naming the
file, so a user fixing one knows what the others will say.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from vt_msgs_py.errors import ConfigError


def load_yaml_mapping(path: str | os.PathLike[str], expected: str) -> dict[str, Any]:
    """The top-level mapping of the YAML file ``path``.

    :param expected: what the mapping should hold, for the error message (e.g. ``'pads,
        taxels_per_pad, scale'``).
    :raises ConfigError: naming the file: unreadable, not valid YAML, or not a mapping.
    """
    source = str(path)
    try:
        text = Path(path).read_text(encoding='utf-8')
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(source, '', f'cannot read: {getattr(error, "strerror", None) or error}') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(source, '', f'not valid YAML: {error}') from None
    if not isinstance(data, dict):
        raise ConfigError(source, '', f'expected a mapping with {expected}; got {type(data).__name__}')
    return data
