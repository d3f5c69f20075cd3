"""The robot-link entry points refuse bad input with one clear line and a non-zero exit."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from snake import cli
from snake.hw import secoc


def _argparse_error(argv: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as ex:
        cli.main(argv)
    assert ex.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "Traceback" not in "\n".join(err)
    return err[-1]


def test_keygen_refuses_existing_files_and_missing_dirs(tmp_path: Path, caplog, capsys):
    key = tmp_path / "k"
    assert cli.main(["keygen", "-o", str(key)]) == 0
    snippet = capsys.readouterr().out
    assert "CONFIG_SNAKE_LINK_KEY=" in snippet and os.stat(key).st_mode & 0o777 == 0o600
    assert cli.main(["keygen", "-o", str(key)]) == 1
    assert "not overwriting a key" in caplog.text
    assert "does not exist" in _argparse_error(["keygen", "-o", str(tmp_path / "no" / "k")],
                                               capsys)


def test_fwsim_needs_exactly_one_of_key_and_insecure(tmp_path: Path, caplog, capsys):
    assert cli.main(["fwsim"]) == 1
    assert "exactly one of --key FILE and --insecure" in caplog.text
    key = tmp_path / "k"
    secoc.write_key(key, secoc.new_key())
    os.chmod(key, 0o644)
    assert cli.main(["fwsim", "--key", str(key)]) == 1
    assert "readable by others" in caplog.text
    assert "port in 0..65535" in _argparse_error(["fwsim", "--insecure", "--listen", "x:99999"],
                                                 capsys)


def test_run_refuses_bad_link_options(tmp_path: Path, caplog):
    key = tmp_path / "k"
    secoc.write_key(key, secoc.new_key())
    cases = [
        (["--robot", "udp://127.0.0.1:9750", "--key", str(key), "--insecure"],
         "exclude each other"),
        (["--robot", "udp://127.0.0.1:0"], "port in 1..65535"),
        (["--robot", "udp://127.0.0.1"], "needs --key FILE"),
        (["--robot", "sim", "--key", str(key)], "are for udp:// robots"),
        (["--robot", "udp://no-such-host.invalid", "--insecure"], "cannot resolve"),
        (["--robot", "udp://127.0.0.1", "--insecure", "--bind", "::1"], "cannot bind"),
    ]
    for args, message in cases:
        caplog.clear()
        assert cli.main(["run", *args, "--duration", "0.1"]) == 1, args
        assert message in caplog.text, (args, caplog.text)
        lines = [r for r in caplog.records if r.levelname == "ERROR"]
        assert len(lines) == 1 and "\n" not in lines[0].getMessage()
