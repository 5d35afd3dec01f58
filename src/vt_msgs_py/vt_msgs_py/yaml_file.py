"""Reading a YAML configuration file, with errors that name it.

Rig files, graph files, calibration and scale files, observation schemas, pad files and price
tables share the ways of going wrong (unreadable, not UTF-8 text, not YAML, and mostly: not a
mapping); each gets the same :class:`~vt_msgs_py.errors.ConfigError` naming the file, so a user
fixing one knows what the others will say. What is wrong inside the document is the caller's to
say, naming the field.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from vt_msgs_py.errors import ConfigError


def load_yaml(path: str | os.PathLike[str], what: str = '') -> Any:
    """The document of the YAML file ``path``, whatever its type (the caller checks its shape).

    :param what: what the file is, for the message (``'rig file'``: "cannot read the rig file: ...").
    :raises ConfigError: naming the file: unreadable, not UTF-8 text, or not valid YAML.
    """
    source = str(path)
    try:
        text = Path(path).read_text(encoding='utf-8')
    except OSError as error:
        raise ConfigError(source, '', f'cannot read{_the(what)}: {error.strerror or error}') from None
    except UnicodeDecodeError as error:
        raise ConfigError(source, '', f'cannot read{_the(what)}: not UTF-8 text ({error})') from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError(source, '', f'not valid YAML: {error}') from None


def load_yaml_mapping(path: str | os.PathLike[str], expected: str, what: str = '') -> dict[str, Any]:
    """The top-level mapping of the YAML file ``path``.

    :param expected: what the mapping should hold, for the error message (e.g. ``'pads,
        taxels_per_pad, scale'``).
    :param what: as for :func:`load_yaml`.
    :raises ConfigError: naming the file: unreadable, not valid YAML, or not a mapping.
    """
    data = load_yaml(path, what)
    if not isinstance(data, dict):
        raise ConfigError(str(path), '', f'expected a mapping with {expected}; got {type(data).__name__}')
    return data


def _the(what: str) -> str:
    return f' the {what}' if what else ''
