"""The command line run in-process, as the CLI tests call it."""

import pytest

from meshlight_cli.main import main


@pytest.fixture
def cli(capsys):
    """``cli(*argv)`` -> (exit status, stdout, stderr) of ``meshlight ARGV`` (arguments
    str()-ed; argparse's exits give their status)."""

    def run(*argv):
        try:
            code = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse
            code = exc.code
        out, err = capsys.readouterr()
        return code, out, err

    return run
