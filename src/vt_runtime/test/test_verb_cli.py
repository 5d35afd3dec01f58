"""The verb dispatcher shared by vt-sensor and vt-sim: usage, exit codes, lazy verb import."""

from __future__ import annotations

import sys
import types

from vt_runtime.verb_cli import dispatch


def test_help_missing_and_unknown_verbs(capsys):
    verbs = {'go': ('never.imported', 'does a thing')}
    assert dispatch('tool', verbs, ['--help']) == 0
    assert 'go           does a thing' in capsys.readouterr().out
    assert dispatch('tool', verbs, []) == 2
    assert 'usage: tool VERB' in capsys.readouterr().err
    assert dispatch('tool', verbs, ['went']) == 2
    assert "tool: unknown verb 'went'" in capsys.readouterr().err


def test_the_verb_module_gets_the_rest_of_the_arguments(monkeypatch):
    seen = []
    module = types.ModuleType('vt_verb_probe')
    module.main = lambda argv: seen.append(argv) or 7
    monkeypatch.setitem(sys.modules, 'vt_verb_probe', module)
    assert dispatch('tool', {'go': ('vt_verb_probe', '')}, ['go', '-x', '1']) == 7
    assert seen == [['-x', '1']]
