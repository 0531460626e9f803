"""The make_worlds command's arguments: ``--help`` prints usage and writes nothing."""

from __future__ import annotations

import pytest

from pr2_assembly.cli import make_worlds


def test_help_prints_usage_and_writes_no_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)  # it once wrote every world into a folder named --help
    with pytest.raises(SystemExit) as exit_info:
        make_worlds.main(["--help"])
    assert exit_info.value.code == 0 and "usage: make_worlds" in capsys.readouterr().out
    assert not list(tmp_path.iterdir())


def test_an_unknown_option_is_refused_in_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exit_info:
        make_worlds.main(["--out", "x"])
    assert exit_info.value.code == 2 and "unrecognized arguments: --out" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
